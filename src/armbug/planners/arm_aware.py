"""The pure halves of the arm-aware planners (`arm-aware`, `rrt-connect`).

A planner sees data only. What needs the robot model -- link clearances, joint-space plans,
collision checks -- is the supervisor's (armbug.supervisors), which hands these planners the
choices it made: `steer` (the following direction the whole arm can take) and `resume`
(back to reactive after a tracked joint-space path).
"""

from __future__ import annotations

import math

import numpy as np

from .base import Mode
from .boundary_following import BoundaryFollowingParams, BoundaryFollowingPlanner, _unit, cross3
from .go_to_goal import GoToGoalPlanner

STEER_PARALLEL_SIN = 1e-3
"""A steering direction within this sine of the obstacle normal cannot fix a plane."""


class ArmAwarePlanner(BoundaryFollowingPlanner):
    """Boundary following whose following plane the arm-aware supervisor may re-choose.

    Same automaton and parameters as boundary-following; `steer(direction)` sets the plane
    so that the tangent t = p x n points along `direction`'s component normal to n."""

    name = "arm-aware"
    Params = BoundaryFollowingParams

    def steer(self, direction_world: np.ndarray, normal_world: np.ndarray) -> bool:
        """Follow along `direction_world` (3,) round the boundary whose outward unit normal at
        the EE is `normal_world` (3,); False when the direction is along the normal."""
        plane, norm = _unit(cross3(normal_world, direction_world))
        if norm <= STEER_PARALLEL_SIN * math.sqrt(float(direction_world @ direction_world)):
            return False
        self.plane_normal_world = plane
        return True

    def resume(self) -> None:
        """Back to GO_TO_GOAL after the supervisor moved the arm (its entry point is stale)."""
        self.mode = Mode.GO_TO_GOAL
        self.followed = None
        self.goal_distance_at_entry = math.inf


class RrtConnectPlanner(GoToGoalPlanner):
    """`rrt-connect`: the supervisor plans in joint space and tracks the plan; this planner
    only finishes the approach (the attractive potential) if the plan ends short of the goal."""

    name = "rrt-connect"

    def resume(self) -> None:
        """Nothing to reset: go-to-goal keeps no state."""
