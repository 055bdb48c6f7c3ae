"""Potential field: attractive potential plus Khatib's repulsive potential.

U_rep = eta/2 (1/rho - 1/rho_0)^2 for rho < rho_0 (rho: distance to the obstacle's surface),
so -grad U_rep = eta (1/rho - 1/rho_0) / rho^2 * n (n: outward unit normal). The default
eta balances the saturated attraction (max_speed) exactly at rho = d_min, so that in the
seed's collinear case the field's equilibrium sits on the d_min sphere: that is the deadlock.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..core.obstacles import Obstacle
from .base import Clearances, Mode, Planner, PlannerOutput, PlannerParams, attractive_velocity, cap_speed

INFLUENCE_MARGIN_M = 0.15
"""Default influence distance rho_0 = d_min + this [m]."""
MIN_RHO_M = 1e-3
"""Distances below this [m] are clamped, so the repulsion stays finite."""


@dataclass(frozen=True)
class PotentialFieldParams(PlannerParams):
    influence_distance: float = 0.0   # rho_0 [m]; 0 means d_min + INFLUENCE_MARGIN_M
    repulsive_gain: float = 0.0       # eta [m^3/s]; 0 means "balanced at d_min" (see module)


class PotentialFieldPlanner(Planner):
    """v = -grad(U_att + U_rep), capped at the speed limit; always GO_TO_GOAL."""

    name = "potential-field"
    Params = PotentialFieldParams
    params: PotentialFieldParams

    def __init__(self, goal_world: np.ndarray, d_min: float, params: PotentialFieldParams | None = None,
                 robot_base_world: np.ndarray | None = None) -> None:
        super().__init__(goal_world, d_min, params, robot_base_world)
        p = self.params
        self.rho_0 = p.influence_distance or d_min + INFLUENCE_MARGIN_M
        if self.rho_0 <= d_min:
            raise InputError("potential-field.influence_distance", f"must exceed d_min = {d_min} m")
        self.eta = p.repulsive_gain or p.max_speed * d_min**2 / (1.0 / d_min - 1.0 / self.rho_0)

    def repulsive_velocity(self, x_world: np.ndarray, obstacles: Sequence[Obstacle]) -> np.ndarray:
        """-grad U_rep summed over the obstacles [m/s]."""
        v = np.zeros(x_world.shape[0])
        for obstacle in obstacles:
            rho, n = obstacle.distance_and_normal(x_world)
            if rho < self.rho_0:
                rho = max(rho, MIN_RHO_M)
                v += self.eta * (1.0 / rho - 1.0 / self.rho_0) / (rho * rho) * n
        return v

    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle],
             clearances: Clearances | None = None) -> PlannerOutput:
        """Attractive plus repulsive velocity [m/s] (its own numpy distances: `clearances` unused)."""
        v = attractive_velocity(x_world, self.goal_world, self.params) + self.repulsive_velocity(x_world, obstacles)
        return PlannerOutput(cap_speed(v, self.params.max_speed), Mode.GO_TO_GOAL)


