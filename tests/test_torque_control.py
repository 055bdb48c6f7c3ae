"""Computed-torque tracking on the exact model: the error obeys the designed second-order
dynamics, the reference follows the velocity commands, and saturation is clipped and counted."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from armbug.control.torque import ComputedTorqueController, JointReference, TorqueGains  # noqa: E402
from armbug.core import iiwa  # noqa: E402
from armbug.core.errors import InputError  # noqa: E402
from armbug.robots.dynamics import ArmDynamics  # noqa: E402

DT_S = 1.0 / 240.0
LIMITS_N_M = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])


@pytest.fixture(scope="module")
def dynamics() -> ArmDynamics:
    return ArmDynamics()


def _simulate(dynamics: ArmDynamics, ctrl: ComputedTorqueController, q0: np.ndarray, commands: np.ndarray,
              qd0: np.ndarray | None = None) -> tuple[np.ndarray, JointReference]:
    """The model itself as the plant, semi-implicit Euler like PyBullet; the errors q_ref - q per step."""
    q, qd = q0.copy(), np.zeros(7) if qd0 is None else qd0.copy()
    ref = JointReference(q0, DT_S)
    errors = []
    for cmd in commands:
        ref.command(cmd)
        tau = ctrl.compute(q, qd, ref).tau_n_m
        qd = qd + DT_S * dynamics.forward_dynamics(q, qd, tau)
        q = q + DT_S * qd
        ref.advance()
        errors.append(ref.q_rad - q)
    return np.array(errors), ref


def test_gains_from_bandwidth_and_damping_ratio() -> None:
    g = TorqueGains(bandwidth_rad_s=20.0, damping_ratio=1.0)
    assert g.kp_1_s2 == pytest.approx(400.0) and g.kd_1_s == pytest.approx(40.0)
    with pytest.raises(InputError, match="bandwidth"):
        TorqueGains(bandwidth_rad_s=0.0)


def test_smooth_reference_is_tracked_exactly_on_the_exact_model(dynamics: ArmDynamics) -> None:
    t = np.arange(480) * DT_S
    commands = 0.3 * np.sin(2.0 * np.pi * 0.5 * t)[:, None] * np.ones(7)
    ctrl = ComputedTorqueController(dynamics, LIMITS_N_M)
    errors, ref = _simulate(dynamics, ctrl, iiwa.HOME_Q_RAD, commands)
    assert np.max(np.abs(errors)) < 1e-9
    np.testing.assert_allclose(ref.q_rad, iiwa.HOME_Q_RAD + DT_S * commands.sum(axis=0), atol=1e-12)
    assert ctrl.saturated_steps == 0


def test_an_initial_error_decays_like_the_designed_loop(dynamics: ArmDynamics) -> None:
    """A 0.01 rad offset with a standing reference: on the exact model every joint's error
    follows the discrete closed loop v' = v + dt (-K_d v - K_p e), e' = e + dt v' (computed
    here independently), which for omega = 20 rad/s, zeta = 1 decays without overshoot."""
    q0 = iiwa.HOME_Q_RAD.copy()
    gains = TorqueGains(20.0, 1.0)
    ctrl = ComputedTorqueController(dynamics, LIMITS_N_M, gains)
    ref = JointReference(q0, DT_S)
    q, qd, history = q0 - 0.01, np.zeros(7), []
    e, v, expected = -0.01, 0.0, []                     # e = q - q_ref
    for _ in range(120):
        ref.command(np.zeros(7))
        tau = ctrl.compute(q, qd, ref).tau_n_m
        qd = qd + DT_S * dynamics.forward_dynamics(q, qd, tau)
        q = q + DT_S * qd
        ref.advance()
        history.append(q - ref.q_rad)
        v = v + DT_S * (-gains.kd_1_s * v - gains.kp_1_s2 * e)
        e = e + DT_S * v
        expected.append(e)
    errors = np.array(history)                                     # (120, 7)
    np.testing.assert_allclose(errors, np.array(expected)[:, None] * np.ones(7), atol=1e-9)
    assert np.all(errors < 1e-12)                                  # no overshoot past the reference
    assert np.max(np.abs(errors[-1])) < 1e-4                       # 0.5 s: 1 % of the offset left


def test_saturation_clips_and_counts(dynamics: ArmDynamics) -> None:
    ctrl = ComputedTorqueController(dynamics, LIMITS_N_M)
    ref = JointReference(iiwa.HOME_Q_RAD, DT_S)
    ref.command(np.full(7, 5.0))                      # 5 rad/s in one step: a huge acceleration
    out = ctrl.compute(iiwa.HOME_Q_RAD, np.zeros(7), ref)
    assert out.saturated and ctrl.saturated_steps == 1
    assert np.all(np.abs(out.tau_n_m) <= LIMITS_N_M)
    assert np.any(np.isclose(np.abs(out.tau_n_m), LIMITS_N_M))
