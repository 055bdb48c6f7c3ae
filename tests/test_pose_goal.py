"""A pose target's goal configuration (robots.pose_ik) and the joint reference towards it
(control.pose_reference, the QP's null-space reference), checked against independent readings:
PyBullet's forward kinematics and mesh distances in a fresh client, the Jacobian's null space."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from armbug.control import ControlInput
from armbug.control.pose_reference import POSE_REFERENCE_SPEED_FRACTION, RAMP_FULL_M, RAMP_START_M, PoseReference
from armbug.control.qp import QpController, QpParams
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


def test_reference_ramps_in_and_keeps_a_fraction_of_the_speed_limits() -> None:
    limits = np.array([2.0, 1.0, 3.0])
    ref = PoseReference(np.array([1.0, -2.0, 0.5]), limits)
    assert ref.weight(RAMP_START_M + 0.01) == 0.0
    assert ref.weight(RAMP_FULL_M) == pytest.approx(1.0) and ref.weight(0.0) == pytest.approx(1.0)
    assert 0.0 < ref.weight(0.5 * (RAMP_START_M + RAMP_FULL_M)) < 1.0
    qd = ref.reference(np.zeros(3))
    assert np.max(np.abs(qd) / limits) == pytest.approx(POSE_REFERENCE_SPEED_FRACTION)
    assert np.allclose(qd / np.linalg.norm(qd), np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5]))


def test_null_space_reference_moves_the_posture_not_the_ee() -> None:
    """The Panda at home, no obstacle: a joint reference in the EE task's null space leaves the EE
    velocity as it was (to 1 mm/s) and moves the joints towards the reference's null-space part."""
    spec = named_robot("panda")
    controller = QpController(QpParams(self_collision=False), spec)
    with ArmSimulation([], "kinematic", spec=spec) as sim:
        sim.reset(spec.home_q_rad)
        jac = sim.ee_jacobian_world()

        def solve(reference: np.ndarray | None) -> np.ndarray:
            inp = ControlInput(spec.home_q_rad, jac, np.array([0.05, 0.0, 0.0]), sim.timestep_s, (),
                               sim.point_jacobians_at_world, [])
            inp.qd_ref_rad_s, inp.qd_ref_weight, inp.qd_ref_in_nullspace = reference, 1.0, True
            return controller.compute(inp).qd_rad_s

        free, ref = solve(None), np.linspace(-0.3, 0.3, spec.num_joints)
        held = solve(ref)
    nullspace = np.eye(spec.num_joints) - np.linalg.pinv(jac) @ jac
    assert np.linalg.norm(jac @ (held - free)) <= 1e-3
    assert np.linalg.norm(nullspace @ (held - ref)) < 0.5 * np.linalg.norm(nullspace @ (free - ref))
