"""Position-only inverse kinematics for the start and target configurations.

Damped Newton iterations on the end-effector position, inside the joint limits, from the
home configuration (and, if that fails, from PyBullet's own IK answer). A position the arm
cannot reach to within `IK_TOLERANCE_M` raises `UnreachableError`: never a silent start
somewhere else.
"""

from __future__ import annotations

import numpy as np

from . import robot
from ._pybullet import pb
from .errors import UnreachableError
from .sim import ArmSimulation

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


def _refine(sim: ArmSimulation, x_target_world: np.ndarray, q_rad: np.ndarray) -> tuple[np.ndarray, float]:
    lower = robot.JOINT_LOWER_RAD + IK_LIMIT_MARGIN_RAD
    upper = robot.JOINT_UPPER_RAD - IK_LIMIT_MARGIN_RAD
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
        nullspace = np.eye(robot.NUM_JOINTS) - jac_pinv @ jac
        dq = jac_pinv @ e
        if err > IK_NULLSPACE_UNTIL_M:
            dq += IK_NULLSPACE_GAIN * nullspace @ (robot.HOME_Q_RAD - q)
        peak = float(np.max(np.abs(dq)))
        if peak > IK_MAX_STEP_RAD:
            dq *= IK_MAX_STEP_RAD / peak
        q = np.clip(q + dq, lower, upper)
    sim.reset(q)
    return q, float(np.linalg.norm(x_target_world - sim.ee_position_world()))


def solve_position_ik(sim: ArmSimulation, x_target_world: np.ndarray, field: str = "target") -> np.ndarray:
    """Joint positions [rad] (7,) putting the end effector at x_target [m] within 0.1 mm.

    Leaves the simulated arm at the answer. Raises UnreachableError naming `field`.
    """
    x_target_world = np.asarray(x_target_world, dtype=float)
    q, residual = _refine(sim, x_target_world, robot.HOME_Q_RAD.copy())
    if residual > IK_TOLERANCE_M:
        q_pb = np.array(pb.calculateInverseKinematics(
            sim.robot_id, robot.EE_LINK_INDEX, x_target_world.tolist(),
            lowerLimits=robot.JOINT_LOWER_RAD.tolist(), upperLimits=robot.JOINT_UPPER_RAD.tolist(),
            jointRanges=(robot.JOINT_UPPER_RAD - robot.JOINT_LOWER_RAD).tolist(),
            restPoses=robot.HOME_Q_RAD.tolist(), maxNumIterations=200,
            physicsClientId=sim.client_id))
        q, residual = _refine(sim, x_target_world, q_pb)
    if residual > IK_TOLERANCE_M:
        raise UnreachableError(field, f"{x_target_world.round(4).tolist()} is not reachable by the "
                                      f"arm (best IK residual {residual * 1000:.1f} mm)")
    return q
