"""Supervisors: what watches a trial with the robot model and collision checks.

They sit above planners, control and robots and beside the trial loop (which asks them each
step): a planner stays pure. `arm-aware` and `rrt-connect` (core.config.SUPERVISED_PLANNERS)
run with an `ArmAwareSupervisor`; see supervisors.arm_aware.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence

import numpy as np

from ..control import Controller
from ..control.qp import ARM_CLEARANCE_M, LINK_MODELS, ee_link_clearance_rule
from ..core.obstacles import Obstacle
from ..core.robot_spec import RobotSpec
from ..planners import Planner
from .arm_aware import ArmAwareSupervisor, SupervisorCounters
from .clearance import ArmClearanceChecker
from .pose_finish import NearGoal, PoseFinish, PoseFinishChecker

SUPERVISOR_METRICS = ("fallback_count", "fallback_time", "planning_time", "planning_attempts", "rechoices", "handbacks",
                      "replans", "planning_capped", "planning_checks", "time_law_time",
                      "planning_cpu_time", "planned_at_start")
"""The supervisor's result.json metrics (None for unsupervised trials, but `planning_capped`: false)."""
UNSUPERVISED_METRICS = {**dict.fromkeys(SUPERVISOR_METRICS), "planning_capped": False}
"""result.json's supervisor metrics of a trial without a supervisor."""


def supervision_clearances(controller: Controller, d_min_m: float) -> tuple[float, float]:
    """(arm clearance, EE-link clearance) [m] that plans and clear IK keep: the QP's own, or
    for a controller without whole-arm clearance (dls) the QP defaults with the mesh rule."""
    arm_m = float(getattr(getattr(controller, "params", None), "arm_clearance", ARM_CLEARANCE_M))
    ee_m = controller.ee_link_clearance_m(d_min_m)
    spec = getattr(controller, "spec", None)
    rule = (ee_link_clearance_rule(arm_m, d_min_m, LINK_MODELS[1]) if spec is None
            else ee_link_clearance_rule(arm_m, d_min_m, LINK_MODELS[1], spec))
    return arm_m, rule if ee_m is None else ee_m


def make_supervisor(planner: Planner, obstacles: Sequence[Obstacle], d_min_m: float, arm_clearance_m: float,
                    ee_link_clearance_m: float, q_target_rad: np.ndarray, dt_s: float,
                    spec: RobotSpec | None = None, arm_clearance_rows: bool = False,
                    pose_goal: bool = False) -> ArmAwareSupervisor:
    """The supervisor of an `arm-aware` or `rrt-connect` trial (the latter plans at once);
    clearances [m] as the controller keeps them, the target configuration q [rad] clear.
    `arm_clearance_rows`: the controller keeps every link clear (the QP) -- then `arm-aware`
    looks at the start for a wedge (the QP's clearance rows pin a link against a joint limit;
    DLS has no such rows). `pose_goal`: q_target is a pose target's goal configuration (plans
    end there only and are tracked to their end)."""
    import toppra  # noqa: F401  (the time law's library: its import, seconds, is not a plan's)

    checker = ArmClearanceChecker(obstacles, d_min_m, arm_clearance_m, ee_link_clearance_m, spec=spec)
    return ArmAwareSupervisor(planner, checker, q_target_rad, dt_s, plan_at_start=planner.name == "rrt-connect",
                              look_at_start=arm_clearance_rows and planner.name == "arm-aware", pose_goal=pose_goal)


POSE_FINISH_MODULES = ("ompl", "toppra", "pinocchio")
"""What a pose finish plans, times and checks with (the `plan` extra); without them a pose target is
the QP's orientation task alone."""


def pose_finish_available() -> bool:
    """Whether the `plan` extra a PoseFinish needs is installed."""
    return all(importlib.util.find_spec(m) is not None for m in POSE_FINISH_MODULES)


def make_pose_finish(obstacles: Sequence[Obstacle], d_min_m: float, arm_clearance_m: float,
                     ee_link_clearance_m: float, q_goal_rad: np.ndarray, target_world: np.ndarray, dt_s: float,
                     ee_speed_cap_m_s: float, seed_rng: np.random.Generator, spec: RobotSpec | None = None,
                     capsules: bool = False, near_goal: NearGoal | None = None,
                     self_clearance_m: float | None = None) -> PoseFinish:
    """A pose target's finish (supervisors.pose_finish): clearances [m] as the controller keeps
    them (`capsules`: the QP keeps them on its capsule model, plans are checked on it too), the clear
    pose goal configuration q [rad], the target position [m], the control period [s], the planner's
    EE speed cap [m/s]; OMPL seeded from `seed_rng`; `near_goal`: q -> a clear pose goal on the arm's
    own branch (or None); `self_clearance_m` [m]: the QP's self rows' (None: no self rows)."""
    import toppra  # noqa: F401  (the time law's library: its import, seconds, is not a plan's)

    checker = PoseFinishChecker(obstacles, d_min_m, arm_clearance_m, ee_link_clearance_m, spec=spec,
                                capsules=capsules, self_clearance_m=self_clearance_m)
    return PoseFinish(checker, q_goal_rad, target_world, dt_s, ee_speed_cap_m_s, seed_rng, near_goal)


__all__ = ["POSE_FINISH_MODULES", "SUPERVISOR_METRICS", "UNSUPERVISED_METRICS", "ArmAwareSupervisor",
           "ArmClearanceChecker", "PoseFinish", "SupervisorCounters", "make_pose_finish", "make_supervisor",
           "pose_finish_available", "supervision_clearances"]
