"""trajectory.npz written compressed (`armbug run`) or not (an experiment's workers) reads back the same."""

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
    traj.save_npz_uncompressed(tmp_path / "b.npz")
    a, b = Trajectory.load_npz(tmp_path / "a.npz"), Trajectory.load_npz(tmp_path / "b.npz")
    for name, value in vars(traj).items():
        assert np.array_equal(getattr(a, name), value, equal_nan=True), name
        assert np.array_equal(getattr(b, name), value, equal_nan=True), name
        assert getattr(b, name).dtype == value.dtype, name
    assert (tmp_path / "b.npz").stat().st_size > (tmp_path / "a.npz").stat().st_size
