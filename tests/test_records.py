"""TrajectoryRecorder, and trajectory.npz written compressed or not: the same arrays."""

from __future__ import annotations

import numpy as np

from armbug.core.records import Trajectory, TrajectoryRecorder


def _trajectory() -> Trajectory:
    rng = np.random.default_rng(3)
    rec = TrajectoryRecorder(50, 7, 2)
    rec.n = 40
    for name in ("t", "q", "qd", "x", "v_des", "d_ee", "tau", "d_arm_obstacles"):
        getattr(rec, name)[:] = rng.normal(size=getattr(rec, name).shape)
    rec.mode[:] = rng.integers(0, 4, size=rec.mode.shape)
    return rec.finish()


def test_uncompressed_and_compressed_npz_hold_the_same_arrays(tmp_path):
    traj = _trajectory()
    traj.save_npz(tmp_path / "a.npz")
    traj.save_npz(tmp_path / "b.npz", compress=False)
    a, b = Trajectory.load_npz(tmp_path / "a.npz"), Trajectory.load_npz(tmp_path / "b.npz")
    for name, value in vars(traj).items():
        assert np.array_equal(getattr(a, name), value, equal_nan=True), name
        assert np.array_equal(getattr(b, name), value, equal_nan=True), name
        assert getattr(b, name).dtype == value.dtype, name
    assert (tmp_path / "b.npz").stat().st_size > (tmp_path / "a.npz").stat().st_size


def test_record_arm_pairs_matches_the_array_reduction():
    """Against the numpy reduction the loop used before (argmin, np.fmin.at, any), on random pairs."""
    rng = np.random.default_rng(7)
    contact = [0.002, 0.0, 0.01]
    for _ in range(200):
        m = int(rng.integers(1, 9))
        links = rng.integers(-1, 7, size=m)
        obstacles = rng.integers(0, 3, size=m)
        distance = np.round(rng.uniform(-0.01, 0.3, size=m), 3)     # ties happen
        rec = TrajectoryRecorder(3, 7, 3)
        touching = rec.record_arm_pairs(1, zip(links.tolist(), obstacles.tolist(), distance.tolist()), contact)
        expected_nearest = np.full(3, np.nan)
        np.fmin.at(expected_nearest, obstacles, distance)
        closest = int(np.argmin(distance))
        assert rec.d_arm[1] == distance[closest] and rec.closest_link[1] == links[closest]
        assert np.array_equal(rec.d_arm_obstacles[1], expected_nearest, equal_nan=True)
        assert touching == bool(np.any(distance <= np.asarray(contact)[obstacles]))
        assert np.isnan(rec.d_arm[0]) and np.isnan(rec.d_arm_obstacles[0]).all()
