"""The planners, by their CLI names."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import InputError
from .arm_aware import ArmAwarePlanner, RrtConnectPlanner
from .base import MODE_NAMES, Mode, Planner, PlannerOutput, PlannerParams
from .boundary_following import BoundaryFollowingPlanner
from .boundary_following_smooth import SmoothBoundaryFollowingPlanner
from .bug2 import Bug2Planner
from .go_to_goal import GoToGoalPlanner
from .potential_field import PotentialFieldPlanner

PLANNERS: dict[str, type[Planner]] = {
    cls.name: cls for cls in (GoToGoalPlanner, PotentialFieldPlanner, BoundaryFollowingPlanner,
                              SmoothBoundaryFollowingPlanner, Bug2Planner, ArmAwarePlanner, RrtConnectPlanner)}


def planner_class(name: str) -> type[Planner]:
    """The planner class called `name`; InputError naming the choices otherwise."""
    if name not in PLANNERS:
        raise InputError("planner", f"unknown planner {name!r}; use one of {list(PLANNERS)}")
    return PLANNERS[name]


def make_planner(name: str, goal_world: np.ndarray, d_min: float, params: dict[str, Any] | None = None,
                 robot_base_world: np.ndarray | None = None) -> Planner:
    """A planner by name with parameters by name (validated); `robot_base_world` [m] is where
    the robot stands (default: the world origin)."""
    cls = planner_class(name)
    return cls(goal_world, d_min, cls.make_params(params or {}), robot_base_world=robot_base_world)


__all__ = ["MODE_NAMES", "Mode", "PLANNERS", "Planner", "PlannerOutput", "PlannerParams",
           "make_planner", "planner_class"]
