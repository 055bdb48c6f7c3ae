"""Position-only inverse kinematics for the start and target configurations.

Damped Newton iterations on the end-effector position, inside the joint limits, from the
home configuration (and, if that fails, from PyBullet's own IK answer). A position the arm
cannot reach to within `IK_TOLERANCE_M` raises `UnreachableError`: never a silent start
somewhere else.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..core.errors import InputError, UnreachableError
from ._pybullet import pb
from .iiwa import ArmSimulation

IK_TOLERANCE_M = 1e-4
"""Accepted position residual [m] (0.1 mm)."""
IK_MAX_ITERATIONS = 300
IK_DAMPING = 0.02
"""Damping of the Newton step [m]."""
IK_MAX_STEP_RAD = 0.2
"""Largest joint change per iteration [rad]."""
IK_NULLSPACE_GAIN = 0.1
"""Pull towards the home configuration in the Jacobian's null space, per iteration."""
IK_NULLSPACE_UNTIL_M = 1e-3
"""The pull stops once the residual is below this [m]: the damped null space is not exact,
and the last iterations must converge on the position alone."""
IK_LIMIT_MARGIN_RAD = 0.05
"""Solutions keep this far inside the joint position limits [rad]."""


def _refine(sim: ArmSimulation, x_target_world: NDArray[np.float64], q_rad: NDArray[np.float64],
            nullspace_gain: float = IK_NULLSPACE_GAIN) -> tuple[NDArray[np.float64], float]:
    spec = sim.spec
    lower = spec.joint_lower_rad + IK_LIMIT_MARGIN_RAD
    upper = spec.joint_upper_rad - IK_LIMIT_MARGIN_RAD
    q = np.clip(q_rad, lower, upper)
    err = np.inf
    for _ in range(IK_MAX_ITERATIONS):
        sim.reset(q)
        e = x_target_world - sim.ee_position_world()
        err = float(np.linalg.norm(e))
        if err <= IK_TOLERANCE_M * 0.1:
            break
        jac = sim.ee_jacobian_world()                                   # (3, 7)
        jjt = jac @ jac.T + IK_DAMPING**2 * np.eye(3)
        jac_pinv = jac.T @ np.linalg.inv(jjt)                           # (7, 3)
        nullspace = np.eye(spec.num_joints) - jac_pinv @ jac
        dq = jac_pinv @ e
        if err > IK_NULLSPACE_UNTIL_M:
            dq += nullspace_gain * nullspace @ (spec.home_q_rad - q)
        peak = float(np.max(np.abs(dq)))
        if peak > IK_MAX_STEP_RAD:
            dq *= IK_MAX_STEP_RAD / peak
        q = np.clip(q + dq, lower, upper)
    sim.reset(q)
    return q, float(np.linalg.norm(x_target_world - sim.ee_position_world()))


CLEARANCE_STEP_RAD = 0.02
"""Largest joint change per clearance-raising iteration [rad]."""
CLEARANCE_ITERATIONS = 400


def raise_arm_clearance(sim: ArmSimulation, q_rad: NDArray[np.float64], x_target_world: NDArray[np.float64],
                        clearance_m: float, skip_links: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """Move q in the end-effector position's null space until every link (but `skip_links`)
    is at least clearance [m] from every obstacle, or for CLEARANCE_ITERATIONS; the EE stays put.

    Gradient steps on the summed squared shortfall of the pairs closer than `clearance`
    (d' = n^T J_p per pair), projected into the null space of the EE Jacobian, with a Newton
    correction that holds the EE position.
    """
    q = q_rad.copy()
    spec = sim.spec
    if skip_links is None:
        skip_links = spec.ee_body_links
    lower = spec.joint_lower_rad + IK_LIMIT_MARGIN_RAD
    upper = spec.joint_upper_rad - IK_LIMIT_MARGIN_RAD
    for _ in range(CLEARANCE_ITERATIONS):
        sim.reset(q)
        pairs = [p for p in sim.arm_proximities(clearance_m)
                 if p.link_index >= 0 and p.link_index not in skip_links]
        if not pairs:
            break
        short = [p for p in pairs if p.distance_m < clearance_m]
        if not short:
            break
        on_link = np.array([p.point_on_link_world for p in short])            # (m, 3)
        normals = on_link - np.array([p.point_on_obstacle_world for p in short])
        normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-9)[:, None]
        jacs = sim.point_jacobians_at_world(np.array([p.link_index for p in short]), on_link)   # (m, 3, 7)
        shortfall = clearance_m - np.array([p.distance_m for p in short])
        # gradient of the summed squared shortfall -(clearance - d)^2 / 2, with d' = n^T J_p
        grad = np.einsum("m,mi,mij->j", shortfall, normals, jacs)
        jac = sim.ee_jacobian_world()
        jac_pinv = np.linalg.pinv(jac)                                   # (7, 3)
        nullspace = np.eye(spec.num_joints) - jac_pinv @ jac
        step = nullspace @ grad
        norm = float(np.linalg.norm(step))
        if norm < 1e-9:
            break                                                        # no null-space direction helps
        dq = CLEARANCE_STEP_RAD * step / norm + jac_pinv @ (x_target_world - sim.ee_position_world())
        q = np.clip(q + dq, lower, upper)
    q, _ = _refine(sim, x_target_world, q, nullspace_gain=0.0)
    return q


def solve_position_ik(sim: ArmSimulation, x_target_world: NDArray[np.float64],
                      field: str = "target") -> NDArray[np.float64]:
    """Joint positions [rad] (7,) putting the end effector at x_target [m] within 0.1 mm:
    Newton steps seeded from home, then from PyBullet's IK, then from IK_RESTARTS fixed restarts.

    Leaves the simulated arm at the answer. Raises UnreachableError naming `field`.
    """
    x_target_world = np.asarray(x_target_world, dtype=float)
    spec = sim.spec
    q, residual = _refine(sim, x_target_world, spec.home_q_rad.copy())
    if residual > IK_TOLERANCE_M:
        q_pb = np.array(pb.calculateInverseKinematics(
            sim.robot_id, spec.ee_link_index, x_target_world.tolist(),
            lowerLimits=spec.joint_lower_rad.tolist(), upperLimits=spec.joint_upper_rad.tolist(),
            jointRanges=(spec.joint_upper_rad - spec.joint_lower_rad).tolist(),
            restPoses=spec.home_q_rad.tolist(), maxNumIterations=200,
            physicsClientId=sim.client_id))[:spec.num_joints]
        q, residual = _refine(sim, x_target_world, q_pb)
    if residual > IK_TOLERANCE_M:
        q, residual = _refine_from_restarts(sim, x_target_world, q, residual)
    if residual > IK_TOLERANCE_M:
        raise UnreachableError(field, f"{x_target_world.round(4).tolist()} is not reachable by the "
                                      f"arm (best IK residual {residual * 1000:.1f} mm)")
    return q


IK_RESTARTS = 20
"""Further seeds of the position IK when the home- and PyBullet-seeded answers miss: drawn
uniformly inside the joint limits by a generator of fixed seed IK_RESTART_SEED (the same
restarts for every trial: a scenario's start IK does not depend on the trial seed)."""
IK_RESTART_SEED = 0


def _refine_from_restarts(sim: ArmSimulation, x_target_world: NDArray[np.float64], q_best: NDArray[np.float64],
                          residual_best: float) -> tuple[NDArray[np.float64], float]:
    """The best of `q_best` and the IK_RESTARTS restarts' answers (the first within tolerance wins)."""
    rng = np.random.default_rng(IK_RESTART_SEED)
    lower, upper = sim.spec.joint_lower_rad + IK_LIMIT_MARGIN_RAD, sim.spec.joint_upper_rad - IK_LIMIT_MARGIN_RAD
    for _ in range(IK_RESTARTS):
        q, residual = _refine(sim, x_target_world, rng.uniform(lower, upper))
        if residual < residual_best:
            q_best, residual_best = q, residual
        if residual_best <= IK_TOLERANCE_M:
            break
    sim.reset(q_best)
    return q_best, residual_best


CLEAR_IK_RESTARTS = 30
"""Random restarts of the clear-IK search after the home-seeded answer (drawn from the trial's generator)."""
CLEAR_IK_TOLERANCE_M = 0.002
"""A configuration is clear when every link is within this [m] of its clearance or farther."""
CLEAR_IK_PREFER_MARGIN_M = 0.015
"""The clear-IK search stops early once a configuration keeps this much [m] beyond the clearances."""


def clearance_shortfall_m(sim: ArmSimulation, arm_clearance_m: float, ee_link_clearance_m: float) -> float:
    """The largest amount [m] by which a link at the arm's current q is nearer an obstacle than
    its clearance (the EE link: `ee_link_clearance_m`, the others `arm_clearance_m`); <= 0: clear."""
    links, _, distance, _, _ = sim.arm_proximity_arrays(max(arm_clearance_m, ee_link_clearance_m))
    keep = links >= 0
    need = np.where(sim.spec.ee_body_mask[links[keep]], ee_link_clearance_m, arm_clearance_m)
    return float(np.max(need - distance[keep])) if np.any(keep) else -math.inf


def self_shortfall_m(sim: ArmSimulation) -> float:
    """How far [m] two non-adjacent links at the arm's current q are nearer than the arm's
    self clearance (PyBullet's meshes, every non-adjacent pair); 0 when none is."""
    need = sim.spec.self_clearance_m
    return max(0.0, need - sim.self_clearance_m(need))


def solve_clear_ik(sim: ArmSimulation, x_world: NDArray[np.float64], arm_clearance_m: float,
                   ee_link_clearance_m: float, rng: np.random.Generator, field: str,
                   prefer_margin_m: float = CLEAR_IK_PREFER_MARGIN_M) -> NDArray[np.float64]:
    """Joint positions [rad] (7,) putting the EE at x [m] (0.1 mm) with every link at its
    clearance [m] (within CLEAR_IK_TOLERANCE_M): the home-seeded IK answer moved in its null
    space (`raise_arm_clearance`), then random restarts until one keeps `prefer_margin_m` [m]
    beyond the clearances (a joint-space plan must leave it) or the restarts run out; the one
    with the most clearance wins. A configuration whose non-adjacent links are nearer than the
    arm's self clearance counts as short by that much (`self_shortfall_m`; the Panda's
    clutter-hard 6 started with links 5 and 7 touching). InputError naming `field` when none is
    clear: the trial cannot start (or end) with the whole arm clear."""
    x_world = np.asarray(x_world, dtype=float)
    q: NDArray[np.float64] = np.array(sim.spec.home_q_rad, dtype=float)
    best = math.inf
    try:
        q = raise_arm_clearance(sim, solve_position_ik(sim, x_world, field), x_world, arm_clearance_m)
        best = clear_ik_shortfall_m(sim, arm_clearance_m, ee_link_clearance_m)
    except UnreachableError:
        pass                                         # the home-seeded IK missed: the restarts may not
    for _ in range(CLEAR_IK_RESTARTS):
        if best <= -prefer_margin_m:
            break
        q_seed = rng.uniform(sim.spec.joint_lower_rad, sim.spec.joint_upper_rad)
        candidate, residual = _refine(sim, x_world, q_seed, nullspace_gain=0.0)
        if residual > IK_TOLERANCE_M:
            continue
        candidate = raise_arm_clearance(sim, candidate, x_world, arm_clearance_m)
        if float(np.linalg.norm(x_world - sim.ee_position_world())) > IK_TOLERANCE_M:
            continue
        shortfall = clear_ik_shortfall_m(sim, arm_clearance_m, ee_link_clearance_m)
        if shortfall < best:
            q, best = candidate, shortfall
    if best <= CLEAR_IK_TOLERANCE_M:
        sim.reset(q)
        return q
    best_found = f"best: {best * 1000:.0f} mm short" if math.isfinite(best) else \
        f"no restart reached it within {IK_TOLERANCE_M * 1000:g} mm"
    raise InputError(field, f"no configuration puts the end effector at {x_world.round(4).tolist()} with every "
                            f"link {arm_clearance_m:.3f} m from the obstacles and the links "
                            f"{sim.spec.self_clearance_m:.3f} m apart ({best_found})")


def clear_ik_shortfall_m(sim: ArmSimulation, arm_clearance_m: float, ee_link_clearance_m: float) -> float:
    """clearance_shortfall_m, or the self shortfall where two links are too near (it then dominates)."""
    shortfall = clearance_shortfall_m(sim, arm_clearance_m, ee_link_clearance_m)
    self_short = self_shortfall_m(sim)
    return max(shortfall, self_short) if self_short > 0.0 else shortfall


def position_ik_near(sim: ArmSimulation, x_world: NDArray[np.float64],
                     q_seed_rad: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """A position-only IK solution [rad] (n,) for the EE at x [m] seeded from q_seed [rad] (its
    branch, near it in joint space); None when the position is not reached (0.1 mm)."""
    q, residual = _refine(sim, np.asarray(x_world, dtype=float), np.asarray(q_seed_rad, dtype=float),
                          nullspace_gain=0.0)
    return q if residual <= IK_TOLERANCE_M else None


def clear_ik_near(sim: ArmSimulation, x_world: NDArray[np.float64], q_seed_rad: NDArray[np.float64],
                  arm_clearance_m: float) -> NDArray[np.float64] | None:
    """An IK solution [rad] (7,) for the EE at x [m] seeded from q_seed [rad] (so on its
    branch), moved in its null space until every link but the EE link keeps `arm_clearance_m`
    [m] where it can (`raise_arm_clearance`); None when the position is not reached (0.1 mm).
    The caller checks the clearance it needs (a goal for the joint-space planner)."""
    q, residual = _refine(sim, np.asarray(x_world, dtype=float), np.asarray(q_seed_rad, dtype=float),
                          nullspace_gain=0.0)
    if residual > IK_TOLERANCE_M:
        return None
    q = raise_arm_clearance(sim, q, np.asarray(x_world, dtype=float), arm_clearance_m)
    reached = float(np.linalg.norm(np.asarray(x_world, dtype=float) - sim.ee_position_world())) <= IK_TOLERANCE_M
    return q if reached else None
