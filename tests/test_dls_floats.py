"""The DLS controller's float parts against independent numpy computations: the damped solve
(its 3x3 system on floats) against np.linalg.solve, and the float within-the-dampers test and
speed ratio against JointPositionLimit.velocity_bounds and JointSpeedLimit.scale, on random
inputs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from armbug.control import ControlInput
from armbug.control.dls import DlsController, DlsParams, dls_solve
from armbug.core.iiwa import IIWA14

SETTINGS = settings(max_examples=150, deadline=None)
TIMESTEP_S = 1.0 / 240.0
seeds = st.integers(0, 2**32 - 1)
OVERSHOOT_RAD = 0.01
"""How far past a position limit a drawn joint may lie [rad] (past the 0.02 rad margin too)."""


def _reference_solve(jac: np.ndarray, v: np.ndarray, params: DlsParams) -> np.ndarray:
    jjt = jac @ jac.T
    w = np.sqrt(max(np.linalg.det(jjt), 0.0))
    w0 = params.manipulability_threshold
    lam_sq = params.damping_max**2 * (1.0 - (w / w0) ** 2) if w < w0 else 0.0
    return np.asarray(jac.T @ np.linalg.solve(jjt + lam_sq * np.eye(3), v))


@SETTINGS
@given(seeds, st.floats(0.01, 1.0))
def test_damped_solve_matches_numpy(seed: int, jac_scale: float) -> None:
    """Well and badly conditioned Jacobians (the damped branch below w_0) alike."""
    rng = np.random.default_rng(seed)
    jac = jac_scale * rng.normal(size=(3, 7))
    v = rng.normal(0.0, 0.3, 3)
    params = DlsParams()
    got = dls_solve(jac, v, params)
    np.testing.assert_allclose(got, _reference_solve(jac, v, params), rtol=1e-9, atol=1e-12)


def _near_limits(seed: int, max_room_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q (7,) [rad] with every joint within max_room_rad of a position limit (some past its
    margin), a random Jacobian (3, 7) and a desired velocity (3,) [m/s]."""
    rng = np.random.default_rng(seed)
    room_rad = rng.uniform(-OVERSHOOT_RAD, max_room_rad + OVERSHOOT_RAD, 7)
    q = rng.choice([-1.0, 1.0], 7) * (IIWA14.joint_upper_rad - room_rad)
    return q, rng.normal(0.0, 0.5, (3, 7)), rng.normal(0.0, 1.0, 3)


@SETTINGS
@given(seeds, st.floats(0.0, 3.0))
def test_fast_path_agrees_with_the_limit_constraints(seed: int, max_room_rad: float) -> None:
    """Joints drawn near (within max_room_rad [rad] of) a position limit, some past its margin:
    where no damper binds, the command is JointSpeedLimit.scale of the solve; where one binds,
    it lies within the damper bounds."""
    ctrl = DlsController()
    q, jac, v = _near_limits(seed, max_room_rad)
    out = ctrl.compute(ControlInput(q, jac, v, TIMESTEP_S))
    lower, upper = ctrl.position_limit.velocity_bounds(q, TIMESTEP_S)
    raw = dls_solve(jac, v, ctrl.params)
    ratio = ctrl._speed_ratio_within_dampers(raw.tolist(), q.tolist(), TIMESTEP_S)
    assert (ratio is not None) == bool(np.all((raw >= lower) & (raw <= upper)))
    if ratio is not None:
        expected, scale = ctrl.speed_limit.scale(raw)
        assert np.array_equal(out.qd_rad_s, expected) and out.speed_scale == scale
    assert np.all(out.qd_rad_s >= lower - 1e-12) and np.all(out.qd_rad_s <= upper + 1e-12)
    assert np.all(np.abs(out.qd_rad_s) <= IIWA14.joint_speed_limit_rad_s * ctrl.speed_limit.safety + 1e-12)


def _reference_clamped(ctrl: DlsController, q: np.ndarray, jac: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Lock-and-resolve on arrays: clamp the joints whose damper binds, re-solve the rest for
    what remains of v (np.linalg.solve inside), until none binds; clip; speed-scale."""
    lower, upper = ctrl.position_limit.velocity_bounds(q, TIMESTEP_S)
    qd = _reference_solve(jac, v, ctrl.params)
    locked = np.zeros(7, dtype=bool)
    for _ in range(7):
        outside = ((qd < lower) | (qd > upper)) & ~locked
        if not outside.any():
            break
        locked |= outside
        qd_locked = np.where(locked, np.clip(qd, lower, upper), 0.0)
        qd = qd_locked + _reference_solve(jac * ~locked, v - jac @ qd_locked, ctrl.params)
    return ctrl.speed_limit.scale(np.clip(qd, lower, upper))[0]


@SETTINGS
@given(seeds, st.floats(0.0, 0.5))
def test_lock_and_resolve_matches_numpy(seed: int, max_room_rad: float) -> None:
    """Joints near their limits so that dampers bind: the float lock-and-resolve gives the array
    algorithm's command."""
    ctrl = DlsController()
    q, jac, v = _near_limits(seed, max_room_rad)
    out = ctrl.compute(ControlInput(q, jac, v, TIMESTEP_S))
    np.testing.assert_allclose(out.qd_rad_s, _reference_clamped(ctrl, q, jac, v), rtol=1e-9, atol=1e-12)
