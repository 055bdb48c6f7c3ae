"""A pose target's finish (supervisors.pose_finish) and the hull model's EE point, against
independent readings: PyBullet's forward kinematics in a client of its own."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armbug.core.obstacles import SphereObstacle
from armbug.core.robot_spec import named_robot
from armbug.robots.hull_distances import HullArm
from armbug.robots.urdf_files import loadable_urdf
from armbug.supervisors import make_pose_finish
from armbug.supervisors.pose_finish import STALL_WINDOW_S
from script_loader import load_script

DT_S = 1.0 / 240.0
HIDDEN = Path(__file__).resolve().parents[1] / "benchmarks" / "hidden_trials.py"


def _pybullet_ee(name: str, q_rad: np.ndarray) -> np.ndarray:
    """The EE link's frame origin [m] at q, read from PyBullet in a fresh client."""
    position, _ = load_script(HIDDEN, "hidden_trials").replayed_ee_pose(name, q_rad)
    return position




def test_hull_ee_point_is_the_ee_links_origin_on_the_panda() -> None:
    """The Panda's EE link (panda_hand) sits 0.107 m past joint 7: the hull model's EE point (what
    plans check against d_min and measure the EE path with) is PyBullet's EE point, not the flange's."""
    spec = named_robot("panda")
    hulls = HullArm([], loadable_urdf(spec), spec.ee_link)
    for q in np.random.default_rng(5).uniform(spec.joint_lower_rad, spec.joint_upper_rad, (3, spec.num_joints)):
        x, _ = hulls.ee_point_and_jacobian(q)
        assert np.linalg.norm(x - _pybullet_ee("panda", q)) < 1e-6


def test_finish_plans_to_the_pose_goal_only_when_the_turn_stalls() -> None:
    """EE at the target, orientation error stuck at 40 deg for STALL_WINDOW_S: the finish plans, and
    integrating its references brings the arm to the pose goal configuration; with the error
    falling 1 deg per 0.1 s it never plans."""
    spec = named_robot("xarm6")
    q_start = spec.home_q_rad.copy()
    q_goal = np.clip(q_start + np.array([0.3, -0.2, 0.2, 0.6, -0.4, 0.8]), spec.joint_lower_rad, spec.joint_upper_rad)
    target = _pybullet_ee("xarm6", q_goal)
    far_ball = [SphereObstacle(np.array([2.0, 2.0, 2.0]), radius_m=0.05)]
    finish = make_pose_finish(far_ball, 0.1, 0.05, 0.05, q_goal, target, DT_S, 0.3, np.random.default_rng(0), spec)
    turning = make_pose_finish(far_ball, 0.1, 0.05, 0.05, q_goal, target, DT_S, 0.3, np.random.default_rng(0), spec)
    try:
        steps = int(STALL_WINDOW_S / DT_S) + 2
        for k in range(3 * steps):
            assert turning.update(target, q_start, 40.0 - k * 10.0 / steps) is None
        assert turning.counters.attempts == 0
        q = q_start.copy()
        for _ in range(steps):
            qd = finish.update(target, q, 40.0)
        assert qd is not None and finish.counters.plans == 1
        for _ in range(int(30.0 / DT_S)):
            if finish.tracker is None:
                break
            qd = finish.update(target, q, 40.0)
            assert qd is not None
            q = q + DT_S * qd
        assert finish.tracker is None and finish.counters.dropped == 0
        assert float(np.max(np.abs(q - q_goal))) < 0.01
    finally:
        finish.close()
        turning.close()
