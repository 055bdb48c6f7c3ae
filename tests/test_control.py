"""armbug.control: the damped-least-squares controller and the joint-limit bounds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from armbug.control import ControlInput, ControlOutput, make_controller
from armbug.control.dls import DlsController, DlsParams, dls_solve
from armbug.control.limits import POSITION_MARGIN_RAD, SPEED_LIMIT_SAFETY, position_damper_bounds
from armbug.core import iiwa
from armbug.core.errors import InputError
from armbug.robots import ArmSimulation

SETTINGS = settings(max_examples=60, deadline=None)
DT = 1.0 / 240.0
PARAMS = DlsParams()
LAMBDA_MAX = PARAMS.damping_max
W0 = PARAMS.manipulability_threshold
LIMIT = iiwa.JOINT_SPEED_LIMIT_RAD_S

seeds = st.integers(0, 2**32 - 1)


def manipulability(jac: np.ndarray) -> float:
    return float(np.sqrt(max(np.linalg.det(jac @ jac.T), 0.0)))


def implied_damping_sq(jac: np.ndarray, v: np.ndarray, qd: np.ndarray) -> float:
    """lambda^2 recovered from the output alone: qd = J^T y with (J J^T + lambda^2 I) y = v."""
    y = np.linalg.lstsq(jac.T, qd, rcond=None)[0]
    return float((v - jac @ jac.T @ y) @ y / (y @ y))


def q_strategy(shrink: float = 0.95) -> st.SearchStrategy[np.ndarray]:
    return st.tuples(*[st.floats(-shrink, shrink)] * iiwa.NUM_JOINTS).map(
        lambda u: np.array(u) * iiwa.JOINT_UPPER_RAD)


# -- dls_solve ----------------------------------------------------------------------------------

@SETTINGS
@given(seed=seeds)
def test_dls_solve_is_the_pseudo_inverse_when_well_conditioned(seed: int) -> None:
    rng = np.random.default_rng(seed)
    jac = rng.normal(size=(3, 7))
    v = rng.normal(size=3)
    if manipulability(jac) < 10 * W0:
        jac *= 3.0
    expected = jac.T @ np.linalg.solve(jac @ jac.T, v)
    got = dls_solve(jac, v, PARAMS)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(jac @ got, v, atol=1e-9)          # exact tracking


@SETTINGS
@given(seed=seeds, scale=st.floats(0.01, 0.12))
def test_dls_damping_follows_the_manipulability(seed: int, scale: float) -> None:
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(3, 7))
    base /= manipulability(base) ** (1 / 3)                 # manipulability 1
    jac = scale * base                                        # manipulability scale^3
    v = rng.normal(size=3)
    w = manipulability(jac)
    lam2 = LAMBDA_MAX**2 * (1.0 - (w / W0) ** 2) if w < W0 else 0.0
    expected = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(3), v)
    got = dls_solve(jac, v, PARAMS)
    np.testing.assert_allclose(got, expected, rtol=1e-7, atol=1e-10)
    assert w < 0.9 * W0                                       # scale <= 0.12: always in the damped band
    assert lam2 > 0.0
    assert implied_damping_sq(jac, v, got) == pytest.approx(lam2, rel=1e-6)


def test_dls_damping_grows_as_manipulability_falls() -> None:
    rng = np.random.default_rng(4)
    base = rng.normal(size=(3, 7))
    base /= manipulability(base) ** (1 / 3)
    v = np.array([0.1, -0.2, 0.05])
    damping = []
    for scale in (0.2, 0.16, 0.12, 0.08, 0.04, 0.02):      # manipulability scale^3; w0 = 0.005
        jac = scale * base
        damping.append(implied_damping_sq(jac, v, dls_solve(jac, v, PARAMS)))
    assert damping[0] == pytest.approx(0.0, abs=1e-12)       # above w0: no damping
    assert all(b > a for a, b in zip(damping, damping[1:]))  # just below w0 (0.16^3) it already damps
    assert damping[-1] < LAMBDA_MAX**2


@SETTINGS
@given(seed=seeds)
def test_dls_rank_deficient_jacobian_gives_a_finite_bounded_answer(seed: int) -> None:
    rng = np.random.default_rng(seed)
    jac = np.outer(rng.normal(size=3), rng.normal(size=7)) + np.outer(rng.normal(size=3), rng.normal(size=7))
    v = rng.normal(size=3)
    qd = dls_solve(jac, v, PARAMS)
    assert np.all(np.isfinite(qd))
    # With full damping every singular direction gains at most sigma / (sigma^2 + lambda^2) <= 1/(2 lambda).
    assert np.linalg.norm(qd) <= np.linalg.norm(v) / (2 * LAMBDA_MAX) * (1 + 1e-9)
    # Nothing is commanded along the missing task direction: qd lies in the row space of J.
    _, _, vt = np.linalg.svd(jac)
    null = vt[2:]                                             # (5, 7): J's null space (rank 2)
    np.testing.assert_allclose(null @ qd, 0.0, atol=1e-9)


def test_dls_zero_jacobian_gives_zero() -> None:
    assert np.array_equal(dls_solve(np.zeros((3, 7)), np.ones(3), PARAMS), np.zeros(7))


# -- DlsController ------------------------------------------------------------------------------

def _compute(q: np.ndarray, jac: np.ndarray, v: np.ndarray, dt: float = DT) -> ControlOutput:
    return DlsController().compute(ControlInput(q_rad=q, ee_jacobian=jac, v_des_world=v, timestep_s=dt))


@SETTINGS
@given(q=q_strategy(), direction=st.tuples(*[st.floats(-1, 1)] * 3), speed=st.floats(0.5, 100.0))
def test_controller_never_exceeds_the_joint_speed_limits(kin_sim: ArmSimulation, q: np.ndarray,
                                                         direction: tuple[float, ...], speed: float) -> None:
    v = np.array(direction)
    if np.linalg.norm(v) < 1e-3:
        v = np.array([1.0, 0.0, 0.0])
    v = speed * v / np.linalg.norm(v)
    kin_sim.reset(q)
    out = _compute(q, kin_sim.ee_jacobian_world(), v)
    assert np.all(np.isfinite(out.qd_rad_s))
    assert np.all(np.abs(out.qd_rad_s) <= LIMIT)
    assert 0.0 < out.speed_scale <= 1.0


@SETTINGS
@given(q=q_strategy(0.6), direction=st.tuples(*[st.floats(-1, 1)] * 3), fill=st.floats(0.3, 0.99))
def test_speed_scaling_keeps_the_direction(kin_sim: ArmSimulation, q: np.ndarray, direction: tuple[float, ...],
                                           fill: float) -> None:
    """When no position limit binds, the output is the plain DLS solution scaled down as a whole."""
    v_dir = np.array(direction)
    if np.linalg.norm(v_dir) < 1e-3:
        v_dir = np.array([0.0, 1.0, 0.0])
    kin_sim.reset(q)
    jac = kin_sim.ee_jacobian_world()
    lower, upper = position_damper_bounds(q, DT)
    qd_dir = dls_solve(jac, v_dir, PARAMS)                    # dls_solve is linear in v
    moving = np.abs(qd_dir) > 1e-12                          # joint 7 does not move the EE point
    assume(moving.any())                                      # (at a singularity v_dir may be unreachable)
    bound = np.where(qd_dir > 0, upper, -lower)[moving]
    v = v_dir * fill * float(np.min(bound / np.abs(qd_dir[moving])))  # the unscaled answer fits the dampers
    unscaled = dls_solve(jac, v, PARAMS)
    assert np.all((unscaled >= lower) & (unscaled <= upper))
    out = _compute(q, jac, v)
    ratio = float(np.max(np.abs(unscaled) / LIMIT))
    assert np.all(np.abs(out.qd_rad_s) <= LIMIT)
    # Parallel, same sense.
    cos = out.qd_rad_s @ unscaled / (np.linalg.norm(out.qd_rad_s) * np.linalg.norm(unscaled))
    assert cos == pytest.approx(1.0, abs=1e-12)
    if ratio <= 0.99:
        np.testing.assert_allclose(out.qd_rad_s, unscaled, rtol=1e-12)
    event("scaled" if ratio > 1.0 else "not scaled")
    if ratio > 1.0:
        assert np.max(np.abs(out.qd_rad_s) / LIMIT) == pytest.approx(SPEED_LIMIT_SAFETY, abs=2e-3)
        assert out.speed_scale == pytest.approx(np.linalg.norm(out.qd_rad_s) / np.linalg.norm(unscaled))


@SETTINGS
@given(q=q_strategy(0.9), joint=st.integers(0, 6), side=st.sampled_from([-1.0, 1.0]),
       room=st.floats(0.0, 0.05), v=st.tuples(*[st.floats(-5, 5)] * 3), dt=st.sampled_from([DT, 0.05, 0.5]))
def test_near_a_position_limit_one_step_stays_inside(kin_sim: ArmSimulation, q: np.ndarray, joint: int,
                                                     side: float, room: float, v: float, dt: float) -> None:
    q = q.copy()
    limit = iiwa.JOINT_UPPER_RAD[joint] if side > 0 else iiwa.JOINT_LOWER_RAD[joint]
    q[joint] = limit - side * (POSITION_MARGIN_RAD + room)   # `room` inside the margin
    kin_sim.reset(q)
    out = _compute(q, kin_sim.ee_jacobian_world(), np.array(v), dt)
    q_next = q + out.qd_rad_s * dt
    inner_low = iiwa.JOINT_LOWER_RAD + POSITION_MARGIN_RAD
    inner_high = iiwa.JOINT_UPPER_RAD - POSITION_MARGIN_RAD
    assert np.all(q_next >= inner_low - 1e-12)
    assert np.all(q_next <= inner_high + 1e-12)
    assert np.all(np.abs(out.qd_rad_s) <= LIMIT)


def test_joint_beyond_the_margin_may_only_move_back() -> None:
    q = iiwa.HOME_Q_RAD.copy()
    q[3] = iiwa.JOINT_UPPER_RAD[3] - POSITION_MARGIN_RAD / 2       # already past the margin
    lower, upper = position_damper_bounds(q, DT)
    assert upper[3] == 0.0 and lower[3] < 0.0
    assert np.all(lower <= 0.0) and np.all(upper >= 0.0)


def test_controller_registry_and_parameter_checks() -> None:
    assert isinstance(make_controller("dls"), DlsController)
    with pytest.raises(InputError, match="controller"):
        make_controller("qp-nope")
    with pytest.raises(InputError, match="damping_max"):
        DlsParams(damping_max=-1.0)


@given(st.integers(0, 2**32 - 1), st.floats(1e-3, 0.1))
@settings(max_examples=50, deadline=None)
def test_joint_position_limit_matches_the_damper_bounds(seed: int, dt: float) -> None:
    """The constraint object's bounds are the velocity damper's, bit for bit."""
    from armbug.control.constraints import JointPositionLimit

    q = np.random.default_rng(seed).uniform(iiwa.JOINT_LOWER_RAD - 0.1, iiwa.JOINT_UPPER_RAD + 0.1)
    lower, upper = JointPositionLimit().velocity_bounds(q, dt)
    ref_lower, ref_upper = position_damper_bounds(q, dt)
    assert np.array_equal(lower, ref_lower) and np.array_equal(upper, ref_upper)
    assert np.all(lower <= 0.0) and np.all(upper >= 0.0)
    low_list, high_list = JointPositionLimit().velocity_bound_lists(q, dt)    # the DLS fast path
    assert np.array_equal(np.array(low_list), lower) and np.array_equal(np.array(high_list), upper)


@given(st.integers(0, 2**32 - 1), st.floats(0.01, 20.0))
@settings(max_examples=50, deadline=None)
def test_joint_speed_limit_scale_matches_scale_to_speed_limits(seed: int, size: float) -> None:
    """JointSpeedLimit.scale keeps the direction, stays within safety x limit, and equals
    limits.scale_to_speed_limits bit for bit."""
    from armbug.control.constraints import JointSpeedLimit
    from armbug.control.limits import scale_to_speed_limits

    qd = np.random.default_rng(seed).normal(size=iiwa.NUM_JOINTS) * size
    scaled, scale = JointSpeedLimit().scale(qd)
    ref, ref_scale = scale_to_speed_limits(qd)
    assert np.array_equal(scaled, ref) and scale == ref_scale
    assert np.all(np.abs(scaled) <= SPEED_LIMIT_SAFETY * iiwa.JOINT_SPEED_LIMIT_RAD_S * (1 + 1e-12))


def test_dls_counters_are_typed_and_empty() -> None:
    """DLS solves no optimisation: its typed counters stay empty."""
    controller = DlsController()
    controller.compute(ControlInput(iiwa.HOME_Q_RAD, np.eye(3, 7), np.zeros(3), 1 / 240))
    assert controller.counters.solve_times_s == [] and controller.counters.safe_stops == 0
