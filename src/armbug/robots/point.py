"""The end effector alone as an ideal holonomic point robot: x += v dt, no arm."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..core.obstacles import Obstacle
from ..core.proximity import LinkProximity
from .base import Simulation


class PointSimulation(Simulation):
    """The end effector alone as an ideal point robot: x += v dt, no arm."""

    mode = "point"
    num_joints = 0
    robot = "point"

    def __init__(self, obstacles: Sequence[Obstacle], start_world: NDArray[np.float64]) -> None:
        super().__init__(obstacles)
        self._x_world = np.array(start_world, dtype=np.float64)     # (3,) [m]

    def ee_position_world(self) -> NDArray[np.float64]:
        """The point's position in the world frame [m], shape (dim,)."""
        return np.copy(self._x_world)

    def ee_jacobian_world(self) -> NDArray[np.float64]:
        """The identity (dim, dim): the command is the point's velocity [m/s]."""
        return np.eye(self._x_world.size)

    def joint_positions_rad(self) -> NDArray[np.float64]:
        """No joints: shape (0,)."""
        return np.zeros(0)

    def joint_velocities_rad_s(self) -> NDArray[np.float64]:
        """No joints: shape (0,)."""
        return np.zeros(0)

    def step(self, command: NDArray[np.float64]) -> None:
        """Move the point by command [m/s] * timestep [s] and the obstacles by theirs."""
        self._x_world = self._x_world + np.asarray(command, dtype=float) * self.timestep_s
        for obstacle in self.obstacles:
            obstacle.advance(self.timestep_s)
        self.time_s += self.timestep_s

    def arm_proximities(self, within_m: float = 0.0) -> list[LinkProximity]:
        """No links: always empty."""
        return []
