"""Go-to-goal: the attractive potential alone. It ignores obstacles (the experiment's baseline)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core.obstacles import Obstacle
from .base import Clearances, Mode, Planner, PlannerOutput, attractive_velocity


class GoToGoalPlanner(Planner):
    """v = k (x_goal - x), capped at the speed limit; always GO_TO_GOAL."""

    name = "go-to-goal"

    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle],
             clearances: Clearances | None = None) -> PlannerOutput:
        return PlannerOutput(attractive_velocity(x_world, self.goal_world, self.params), Mode.GO_TO_GOAL)
