"""The swept rows' geometry (control.swept): each link capsule against a moving ball's corridor,
checked against a brute-force sampling of both."""

from __future__ import annotations

import numpy as np

from armbug.control.swept import corridor_balls, predicted_path, swept_pair_rows
from armbug.core.motion import SweepMotion
from armbug.core.obstacles import BoxObstacle, SphereObstacle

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


def test_corridor_balls_follow_the_prescribed_sweep_or_the_estimate_held():
    """A sweeping sphere's corridor: its own sweep ahead of its time (the closed form, not
    `position_at`), or the sensor's velocity estimate held; a box and a still sphere sweep none."""
    sweep = SweepMotion(axis_world=np.array([0.0, 1.0, 0.0]), amplitude_m=0.3, period_s=4.0, phase_rad=0.5)
    ball = SphereObstacle(np.array([-0.4, 0.0, 0.5]), radius_m=0.08, motion=sweep)
    ball.advance(1.3)
    still = SphereObstacle(np.array([0.3, 0.3, 0.3]), radius_m=0.05)
    tray = BoxObstacle(np.array([0.0, 0.0, 0.2]), half_extents_m=np.array([0.1, 0.1, 0.01]),
                       velocity_world=np.array([0.1, 0.0, 0.0]))
    [(path, radius, path_v)] = corridor_balls([still, ball, tray], None, 1.0, 4)
    w = 2.0 * np.pi / 4.0
    for i, t in enumerate(1.3 + np.linspace(0.0, 1.0, 5)):
        expected_y = 0.3 * (np.sin(w * t + 0.5) - np.sin(0.5))
        np.testing.assert_allclose(path[i], [-0.4, expected_y, 0.5], atol=1e-12)
        np.testing.assert_allclose(path_v[i], [0.0, 0.3 * w * np.cos(w * t + 0.5), 0.0], atol=1e-12)
    assert radius == 0.08
    estimate = np.array([0.0, 0.2, -0.1])
    [(held, _, held_v)] = corridor_balls([still, ball, tray], [np.zeros(3), estimate, np.zeros(3)], 1.0, 4)
    np.testing.assert_allclose(held[-1], ball.center_world + estimate)
    np.testing.assert_allclose(held_v, np.tile(estimate, (5, 1)))


def test_the_corridor_velocity_is_continuous_where_two_segments_meet():
    """A bent corridor (a ball turning from +x to +y, velocities changing along it) and a link
    beside the bend's centre, moved by +-1e-9 m: the row's velocity is the bend's velocity whichever
    segment argmin picks (before: either segment's start velocity, a 0.3 m/s jump between calls),
    and halfway along a segment it is the mean of the segment's end velocities."""
    path = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.2, 0.0]])
    path_v = np.array([[0.3, 0.0, 0.0], [0.15, 0.15, 0.0], [0.0, 0.3, 0.0]])
    bend_out = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)                   # outside the bend, off both segments
    for nudge in (-1e-9, 0.0, 1e-9):
        tip = path[1] + 0.3 * bend_out + nudge * np.array([1.0, 1.0, 0.0])
        rows, velocities = swept_pair_rows((np.array([3]), tip[None, :], tip[None, :] + [0.0, 0.0, 0.1],
                                            np.array([0.02])), [(path, 0.05, path_v)], 1.0)
        assert len(rows) == 1
        np.testing.assert_allclose(velocities[0], path_v[1], atol=1e-6)
    beside = np.array([[0.1, -0.3, 0.0]])                                  # beside segment 0's middle
    _, velocities = swept_pair_rows((np.array([3]), beside, beside + [0.0, 0.0, 0.1], np.array([0.02])),
                                    [(path, 0.05, path_v)], 1.0)
    np.testing.assert_allclose(velocities[0], 0.5 * (path_v[0] + path_v[1]), atol=1e-9)
