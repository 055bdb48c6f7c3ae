"""A pose target's goal configuration (robots.pose_ik), checked against independent readings:
PyBullet's forward kinematics and mesh distances in a fresh client."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from armbug.core.obstacles import SphereObstacle
from armbug.core.orientation import orientation_error_deg
from armbug.core.robot_spec import named_robot
from armbug.robots import ArmSimulation
from armbug.robots.pose_ik import solve_clear_pose_ik
from armbug.robots.urdf_files import loadable_urdf

CLEARANCE_M = 0.05
BALL_RADIUS_M = 0.02


@pytest.mark.parametrize(("name", "seed"), [("xarm6", 41), ("panda", 42)])
def test_clear_pose_ik_replays_in_a_fresh_client(name: str, seed: int) -> None:
    """A pose drawn from a random configuration near home, a ball 15 cm from its EE and clear of the
    arm there: the solution
    (seeded from home, not from the drawn q) puts the EE there within 0.1 mm and 0.05 deg and every
    link >= the clearance less 2 mm, read from PyBullet in a client of its own."""
    spec = named_robot(name)
    rng = np.random.default_rng(seed)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)

        def fk(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            for j, v in zip(spec.joint_indices, q):
                pb.resetJointState(body, j, float(v), physicsClientId=cid)
            state = pb.getLinkState(body, spec.ee_link_index, computeForwardKinematics=True, physicsClientId=cid)
            return np.array(state[4]), np.array(state[5])

        sphere = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=BALL_RADIUS_M,
                                                                 physicsClientId=cid), physicsClientId=cid)
        ee_body = {k for k in range(len(spec.ee_body_mask)) if spec.ee_body_mask[k]}

        def arm_clearance(center: np.ndarray) -> float:
            pb.resetBasePositionAndOrientation(sphere, center.tolist(), [0, 0, 0, 1], physicsClientId=cid)
            near = pb.getClosestPoints(body, sphere, 1.0, physicsClientId=cid)
            return min([1.0, *[c[8] for c in near if c[3] >= 0 and c[3] not in ee_body]])

        q_drawn = np.clip(spec.home_q_rad + rng.uniform(-0.4, 0.4, spec.num_joints), spec.joint_lower_rad,
                          spec.joint_upper_rad)
        x, quat = fk(q_drawn)
        center = next(c for c in (x + 0.15 * np.array(d) for d in ((0, 0, 1), (0, 1, 0), (0, -1, 0), (1, 0, 0)))
                      if arm_clearance(c) >= CLEARANCE_M + 0.02)        # clear at the drawn q: the pose is reachable
        with ArmSimulation([SphereObstacle(center, radius_m=BALL_RADIUS_M)], "kinematic", spec=spec) as sim:
            q = solve_clear_pose_ik(sim, x, quat, CLEARANCE_M, 0.02, rng, [spec.home_q_rad])
        assert q is not None
        got_x, got_quat = fk(q)
        assert np.linalg.norm(got_x - x) <= 1e-4
        assert orientation_error_deg(got_quat, quat) <= 0.05
        assert arm_clearance(center) >= CLEARANCE_M - 0.002
    finally:
        pb.disconnect(physicsClientId=cid)
