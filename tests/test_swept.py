"""The swept rows' geometry (control.swept): each link capsule against a moving ball's corridor,
checked against a brute-force sampling of both."""

from __future__ import annotations

import numpy as np

from armbug.control.swept import predicted_path, swept_pair_rows

SAMPLES = 200
"""Points along each segment of the brute-force check."""


def _brute_distance_m(a, b, r_link, path, r_ball):
    """The smallest surface distance [m] between a capsule a-b (radius r_link) and the capsules
    along `path` (radius r_ball), by sampling both axes."""
    s = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    on_link = a + s * (b - a)                                                   # (S, 3)
    best = np.inf
    for p, q in zip(path[:-1], path[1:]):
        on_path = p + s * (q - p)
        gaps = np.linalg.norm(on_link[:, None, :] - on_path[None, :, :], axis=2)
        best = min(best, float(gaps.min()))
    return best - r_link - r_ball


def test_swept_rows_match_a_sampled_distance_and_lie_on_both_surfaces():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(20):
        k = 3
        a, b = rng.uniform(-0.3, 0.3, (k, 3)), rng.uniform(-0.3, 0.3, (k, 3))
        radii = rng.uniform(0.03, 0.08, k)
        centre, velocity = rng.uniform(-0.4, 0.4, 3), rng.uniform(-0.5, 0.5, 3)
        path, path_v = predicted_path(centre, velocity, 1.0, 5)
        r_ball = float(rng.uniform(0.05, 0.12))
        rows, velocities = swept_pair_rows((np.arange(k), a, b, radii), [(path, r_ball, path_v)], np.inf)
        assert len(rows) == k and len(velocities) == k
        for row in rows:
            link, index, distance = int(row[0]), int(row[1]), row[2]
            on_link, on_ball = np.array(row[3:6]), np.array(row[6:9])
            expected = _brute_distance_m(a[link], b[link], radii[link], path, r_ball)
            assert expected - 2e-3 <= distance <= expected + 1e-9          # sampling only overestimates
            if distance > 0.0:
                assert abs(float(np.linalg.norm(on_link - on_ball)) - distance) < 1e-9
            np.testing.assert_allclose(velocities[index], velocity)      # held: the same everywhere
            checked += 1
    assert checked == 60


def test_only_pairs_within_reach_are_rows_and_a_still_ball_sweeps_a_point():
    a, b = np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 0.2]])
    path, path_v = predicted_path(np.array([0.5, 0.0, 0.1]), np.array([-0.2, 0.0, 0.0]), 1.0, 5)
    rows, _ = swept_pair_rows((np.array([2]), a, b, np.array([0.05])), [(path, 0.1, path_v)], 0.2)
    assert len(rows) == 1 and rows[0][0] == 2.0
    assert abs(rows[0][2] - (0.3 - 0.15)) < 1e-9                                # the corridor ends at x = 0.3
    far, _ = swept_pair_rows((np.array([2]), a, b, np.array([0.05])), [(path, 0.1, path_v)], 0.1)
    assert far == []
    still, still_v = predicted_path(np.array([0.5, 0.0, 0.1]), np.zeros(3), 1.0, 5)
    rows, _ = swept_pair_rows((np.array([2]), a, b, np.array([0.05])), [(still, 0.1, still_v)], 1.0)
    assert abs(rows[0][2] - (0.5 - 0.15)) < 1e-9
