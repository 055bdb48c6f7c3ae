"""The three planners, by their CLI names."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from .base import MODE_NAMES, Mode, Planner, PlannerOutput, PlannerParams
from .boundary_following import BoundaryFollowingPlanner
from .go_to_goal import GoToGoalPlanner
from .potential_field import PotentialFieldPlanner

PLANNERS: dict[str, type[Planner]] = {
    cls.name: cls for cls in (GoToGoalPlanner, PotentialFieldPlanner, BoundaryFollowingPlanner)}


def planner_class(name: str) -> type[Planner]:
    """The planner class called `name`; InputError naming the choices otherwise."""
    if name not in PLANNERS:
        raise InputError("planner", f"unknown planner {name!r}; use one of {list(PLANNERS)}")
    return PLANNERS[name]


def make_planner(name: str, goal_world: np.ndarray, d_min: float,
                 params: dict[str, Any] | None = None) -> Planner:
    """A planner by name with parameters by name (validated)."""
    cls = planner_class(name)
    return cls(goal_world, d_min, cls.make_params(params or {}))


__all__ = ["MODE_NAMES", "Mode", "PLANNERS", "Planner", "PlannerOutput", "PlannerParams",
           "make_planner", "planner_class"]
