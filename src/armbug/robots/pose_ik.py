"""Pose inverse kinematics: the goal configuration of a pose target (EE position and orientation).

Damped Newton iterations on the 6-D error [position (m); rotation vector (rad)] with the EE's
linear and angular Jacobians (PyBullet's, the simulated arm's own), inside the joint limits,
from given seeds (the position IK's target configuration, the start's, home) and then random
restarts. A solution counts only when every link keeps its clearance from the obstacles and the
non-adjacent links their self clearance (ik.clear_ik_shortfall_m): the goal a joint-space plan
ends at must itself be clear. None when no seed or restart gives one.
`PoseGoalSearch` runs it on a kinematic copy of the arm (its own PyBullet client), so the
simulated arm is not moved.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..core.obstacles import Obstacle
from ..core.orientation import rotation_error_world
from ..core.robot_spec import RobotSpec
from .iiwa import ArmSimulation
from .ik import CLEAR_IK_TOLERANCE_M, IK_LIMIT_MARGIN_RAD, IK_MAX_STEP_RAD, IK_TOLERANCE_M, clear_ik_shortfall_m

POSE_IK_TOLERANCE_RAD = np.radians(0.05)
"""Accepted orientation residual [rad] (0.05 deg; the position's is ik.IK_TOLERANCE_M)."""
POSE_IK_MAX_ITERATIONS = 200
POSE_IK_DAMPING = 0.02
"""Damping of the 6-D Newton step [m or rad]."""
POSE_IK_RESTARTS = 40
"""Random seeds (the trial's generator, inside the joint limits) after the given ones."""


def refine_pose(sim: ArmSimulation, x_world: NDArray[np.float64], quat_xyzw: NDArray[np.float64],
                q_seed_rad: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, float]:
    """Newton iterations from q_seed [rad]; (q, position residual [m], orientation residual [rad]).
    Leaves the simulated arm at q."""
    spec = sim.spec
    lower = spec.joint_lower_rad + IK_LIMIT_MARGIN_RAD
    upper = spec.joint_upper_rad - IK_LIMIT_MARGIN_RAD
    q = np.clip(np.asarray(q_seed_rad, dtype=float), lower, upper)
    error = np.zeros(6)
    for _ in range(POSE_IK_MAX_ITERATIONS):
        sim.reset(q)
        error[:3] = x_world - sim.ee_position_world()
        error[3:] = rotation_error_world(sim.ee_orientation_world(), quat_xyzw)
        if (np.linalg.norm(error[:3]) <= 0.1 * IK_TOLERANCE_M
                and np.linalg.norm(error[3:]) <= 0.1 * POSE_IK_TOLERANCE_RAD):
            break
        jac = np.vstack([sim.ee_jacobian_world(), sim.ee_angular_jacobian_world()])      # (6, n)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + POSE_IK_DAMPING**2 * np.eye(6), error)
        peak = float(np.max(np.abs(dq)))
        if peak > IK_MAX_STEP_RAD:
            dq *= IK_MAX_STEP_RAD / peak
        q = np.clip(q + dq, lower, upper)
    sim.reset(q)
    position = float(np.linalg.norm(x_world - sim.ee_position_world()))
    angle = float(np.linalg.norm(rotation_error_world(sim.ee_orientation_world(), quat_xyzw)))
    return q, position, angle


def capsule_shortfall_m(sim: ArmSimulation, arm_clearance_m: float, ee_link_clearance_m: float) -> float:
    """ik.clearance_shortfall_m on the QP's conservative capsules (robots.link_capsules) instead
    of the meshes: a goal the capsule-model QP can reach keeps its clearances on them (the Panda's
    link 5 capsule is ~6 cm nearer a ball than its mesh in places)."""
    rows = [r for r in sim.capsule_proximity_rows(max(arm_clearance_m, ee_link_clearance_m)) if r[0] >= 0]
    if not rows:
        return -np.inf
    mask = sim.spec.ee_body_mask
    return max((ee_link_clearance_m if mask[int(r[0])] else arm_clearance_m) - r[2] for r in rows)


def pose_shortfall_m(sim: ArmSimulation, arm_clearance_m: float, ee_link_clearance_m: float,
                     capsules: bool) -> float:
    """How far [m] the arm's current q is from clear: the meshes' (obstacles and self) and, with
    `capsules`, the capsules' too."""
    short = clear_ik_shortfall_m(sim, arm_clearance_m, ee_link_clearance_m)
    return max(short, capsule_shortfall_m(sim, arm_clearance_m, ee_link_clearance_m)) if capsules else short


def solve_clear_pose_ik(sim: ArmSimulation, x_world: NDArray[np.float64], quat_xyzw: NDArray[np.float64],
                        arm_clearance_m: float, ee_link_clearance_m: float, rng: np.random.Generator,
                        seeds_rad: Sequence[NDArray[np.float64]], capsules: bool = False,
                        restarts: int = POSE_IK_RESTARTS) -> NDArray[np.float64] | None:
    """The first clear configuration [rad] (n,) with the EE at x [m] (0.1 mm) and at the orientation
    [x, y, z, w] (0.05 deg): from each of `seeds_rad` in turn, then `restarts` random seeds;
    clear = every link within CLEAR_IK_TOLERANCE_M of its clearance [m] or farther (on the meshes,
    and with `capsules` on the QP's capsules) and no non-adjacent pair nearer than the self
    clearance. None when there is none. Moves the arm."""
    x_world = np.asarray(x_world, dtype=float)
    quat_xyzw = np.asarray(quat_xyzw, dtype=float)
    spec = sim.spec
    randoms = (rng.uniform(spec.joint_lower_rad, spec.joint_upper_rad) for _ in range(restarts))
    for seed in (*seeds_rad, *randoms):
        q, position, angle = refine_pose(sim, x_world, quat_xyzw, seed)
        if position > IK_TOLERANCE_M or angle > POSE_IK_TOLERANCE_RAD:
            continue
        if pose_shortfall_m(sim, arm_clearance_m, ee_link_clearance_m, capsules) <= CLEAR_IK_TOLERANCE_M:
            return q
    return None


class PoseGoalSearch:
    """Clear pose goals for one target (x [m], quaternion [x, y, z, w]) among the obstacles
    (as they are at t = 0), on a kinematic copy of the arm; clearances [m] as the trial keeps them
    (`capsules`: on the QP's capsule model too)."""

    def __init__(self, obstacles: Sequence[Obstacle], spec: RobotSpec, x_world: NDArray[np.float64],
                 quat_xyzw: NDArray[np.float64], clearances_m: tuple[float, float], rng: np.random.Generator,
                 capsules: bool = False) -> None:
        self._sim = ArmSimulation(obstacles, "kinematic", spec=spec)
        self._x, self._quat = np.asarray(x_world, dtype=float), np.asarray(quat_xyzw, dtype=float)
        self._clearances, self._rng, self._capsules = clearances_m, rng, capsules

    def first(self, seeds_rad: Sequence[NDArray[np.float64]]) -> NDArray[np.float64] | None:
        """From the seeds, then the random restarts (solve_clear_pose_ik)."""
        return solve_clear_pose_ik(self._sim, self._x, self._quat, *self._clearances, self._rng, seeds_rad,
                                   self._capsules)

    def near(self, q_rad: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The clear pose goal Newton's iterations reach from q [rad] alone (no restarts: the arm's
        own branch, near in joint space), or None."""
        return solve_clear_pose_ik(self._sim, self._x, self._quat, *self._clearances, self._rng, [q_rad],
                                   self._capsules, restarts=0)

    def close(self) -> None:
        self._sim.close()
