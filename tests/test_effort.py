"""Effort integrals against values computed by hand on synthetic trajectories."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given
from hypothesis import strategies as st

from armbug.core import effort

FloatArray = npt.NDArray[np.float64]


def test_torque_effort_and_energy_by_hand() -> None:
    t = np.array([0.0, 0.5, 1.5, 2.0])                     # dt = 0.5, 1.0, 0.5 (last row adds nothing)
    tau = np.array([[1.0, 2.0], [3.0, 0.0], [0.0, -1.0], [100.0, 100.0]])
    qd = np.array([[2.0, -1.0], [1.0, 5.0], [-2.0, 3.0], [9.0, 9.0]])
    # |tau|^2 = 5, 9, 1 -> 5*0.5 + 9*1 + 1*0.5 = 12
    assert effort.effort_torque(t, tau) == pytest.approx(12.0)
    # |tau_i qd_i| sums = 2+2, 3+0, 0+3 -> 4*0.5 + 3*1 + 3*0.5 = 6.5 J
    assert effort.energy(t, tau, qd) == pytest.approx(6.5)
    g = np.array([[1.0, 2.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    # |tau - g|^2 = 0, 4, 1 -> 0 + 4 + 0.5
    assert effort.effort_dynamic(t, tau, g) == pytest.approx(4.5)


def test_accel_effort_of_a_constant_acceleration() -> None:
    dt, a = 0.01, 2.0
    t = np.arange(101, dtype=np.float64) * dt                      # 1 s
    qd = np.asarray(np.stack([a * t, -0.5 * a * t], axis=1), dtype=np.float64)  # qdd = (2, -1) rad/s^2
    assert effort.effort_accel(t, qd) == pytest.approx((4.0 + 1.0) * 1.0)


def test_jerk_of_a_cubic_is_its_constant_third_derivative() -> None:
    dt = 1.0 / 240.0
    t = np.arange(241, dtype=np.float64) * dt
    x = np.asarray(np.stack([t**3, np.zeros_like(t), 0.5 * t**3], axis=1), dtype=np.float64)  # x''' = (6, 0, 3)
    # 238 third differences, each |x'''|^2 = 45, times dt
    assert effort.jerk_ee(t, x) == pytest.approx(45.0 * 238 * dt, rel=1e-6)
    line: FloatArray = 2.0 * t[:, None] * np.ones((1, 3))
    assert effort.jerk_ee(t, line) == pytest.approx(0.0, abs=1e-9)


def test_jerk_refuses_uneven_steps() -> None:
    with pytest.raises(ValueError, match="uniformly"):
        effort.jerk_ee(np.array([0.0, 0.1, 0.3, 0.4, 0.5]), np.zeros((5, 3)))


def test_max_torque_ratio() -> None:
    tau = np.array([[10.0, -20.0], [-30.0, 5.0]])
    assert effort.max_torque_ratio(tau, np.array([40.0, 10.0])) == pytest.approx(2.0)
    assert math.isnan(effort.max_torque_ratio(np.zeros((0, 2)), np.array([1.0, 1.0])))


@given(st.floats(0.1, 10.0), st.integers(5, 50))
def test_integrals_scale_as_their_units_say(scale: float, steps: int) -> None:
    """Torque effort is quadratic in tau, energy linear in tau and in qd."""
    rng = np.random.default_rng(steps)
    t = np.cumsum(rng.uniform(0.001, 0.01, steps))
    tau, qd = rng.normal(size=(steps, 7)), rng.normal(size=(steps, 7))
    assert effort.effort_torque(t, scale * tau) == pytest.approx(scale**2 * effort.effort_torque(t, tau))
    assert effort.energy(t, scale * tau, qd) == pytest.approx(scale * effort.energy(t, tau, qd))


def test_effort_metrics_of_a_synthetic_record() -> None:
    """core.metrics.effort_metrics on a 4-step record with hand-computed integrals."""
    from armbug.core.metrics import effort_metrics
    from armbug.core.records import TrajectoryRecorder

    rec = TrajectoryRecorder(4, 2, 1)
    rec.n = 4
    rec.t[:] = [0.0, 0.5, 1.0, 1.5]
    rec.qd[:] = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 0.0]]
    rec.x[:, 0] = [0.0, 0.0, 0.0, 0.125]                  # one jerk: 0.125 / 0.5^3 = 1 m/s^3
    rec.tau[:3] = [[1.0, 2.0], [3.0, 0.0], [0.0, -1.0]]    # the last row: no step taken (NaN)
    rec.tau_gravity[:] = [[1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    rec.x_ref[:] = rec.x
    rec.x_ref[2, 1] = 0.003
    m = effort_metrics(rec.finish(), np.array([4.0, 4.0]))
    assert m["effort_torque"] == pytest.approx((5 + 9 + 1) * 0.5)
    assert m["effort_dynamic"] == pytest.approx((4 + 4 + 1) * 0.5)
    assert m["energy"] == pytest.approx((0 + 3 + 2) * 0.5)
    assert m["effort_accel"] == pytest.approx((4 + 16 + 20) * 0.5)   # qdd: (2,0), (0,4), (-2,-4)
    assert m["jerk_ee"] == pytest.approx(1.0 * 0.5)
    assert m["max_torque_ratio"] == pytest.approx(0.75)
    assert effort_metrics(rec.finish(), None)["max_torque_ratio"] is None    # an arm without torque limits
    assert m["tracking_error"] == pytest.approx(0.003)


def test_an_old_record_without_torques_loads_with_nan(tmp_path: Path) -> None:
    from dataclasses import fields

    from armbug.core.records import Trajectory, TrajectoryRecorder

    rec = TrajectoryRecorder(3, 7, 1)
    rec.n = 3
    old = {f.name: getattr(rec.finish(), f.name) for f in fields(Trajectory)
           if f.name not in ("tau", "tau_gravity", "x_ref")}
    np.savez_compressed(tmp_path / "old.npz", **old)
    loaded = Trajectory.load_npz(tmp_path / "old.npz")
    assert loaded.tau.shape == (3, 7) and np.all(np.isnan(loaded.tau))
    assert loaded.x_ref.shape == (3, 3)
