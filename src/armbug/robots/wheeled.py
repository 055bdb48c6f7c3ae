"""Wheeled robots in the plane: the base pose, the reference point ahead of it, and the kinematic unicycle.

A `WheeledSimulation` takes (forward speed [m/s], yaw rate [rad/s]) each `step`
(`command_kind = "unicycle"`); the trial turns the planner's velocity of the reference point
into that command with control.diff_drive, using the limits of the robot's facts (core.husky).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..core import husky
from ..core.obstacles import Obstacle
from ..core.planar import footprint_box, footprint_clearance_m, reference_point_world, unicycle_step
from ..core.proximity import LinkProximity
from .base import Simulation


def start_pose(start_world: NDArray[np.float64], target_world: NDArray[np.float64],
               ahead_m: float) -> NDArray[np.float64]:
    """The base pose (x [m], y [m], yaw [rad]) facing the target whose reference point is the start."""
    heading = target_world - start_world
    yaw = math.atan2(float(heading[1]), float(heading[0]))
    return np.array([start_world[0] - ahead_m * math.cos(yaw), start_world[1] - ahead_m * math.sin(yaw), yaw])


class WheeledSimulation(Simulation):
    """A planar base driven by (v [m/s], w [rad/s]); its reference point is the planner's x."""

    num_joints = 0
    robot = "husky"
    command_kind = "unicycle"
    ahead_m = husky.REFERENCE_AHEAD_M
    """The reference point's distance ahead of the base [m]."""

    def __init__(self, obstacles: Sequence[Obstacle], start_world: NDArray[np.float64],
                 target_world: NDArray[np.float64]) -> None:
        super().__init__(obstacles)
        self._initial_pose = start_pose(start_world, target_world, self.ahead_m)
        self.base_world = np.array(self._initial_pose[:2])

    def base_pose(self) -> NDArray[np.float64]:
        """Base x [m], y [m], yaw [rad]."""
        raise NotImplementedError

    def ee_position_world(self) -> NDArray[np.float64]:
        """The reference point [m], shape (2,)."""
        return reference_point_world(self.base_pose(), self.ahead_m)

    def body_clearance_m(self) -> float:
        """Smallest distance [m] from the robot's body to any obstacle surface (the footprint box).
        Obstacles are measured nearest first by a lower bound -- the base's surface distance less
        the footprint's circumscribed radius (a surface distance changes by at most the distance
        moved) -- and only while that bound is below the best found: the minimum over all of them."""
        pose = self.base_pose()
        body = footprint_box(pose, husky.HALF_LENGTH_M, husky.HALF_WIDTH_M)
        reach = math.hypot(husky.HALF_LENGTH_M, husky.HALF_WIDTH_M)
        base = pose[:2].tolist()
        bounds = sorted((o.distance_and_normal_floats(base)[0] - reach, k) for k, o in enumerate(self.obstacles))
        best = math.inf
        for bound, k in bounds:
            if bound >= best:
                break
            best = min(best, footprint_clearance_m(body, self.obstacles[k]))
        return best

    def ee_jacobian_world(self) -> NDArray[np.float64]:
        """Not an arm: (2, 0)."""
        return np.zeros((2, 0))

    def joint_positions_rad(self) -> NDArray[np.float64]:
        """No arm joints: shape (0,)."""
        return np.zeros(0)

    def joint_velocities_rad_s(self) -> NDArray[np.float64]:
        """No arm joints: shape (0,)."""
        return np.zeros(0)

    def arm_proximities(self, within_m: float = 0.0) -> list[LinkProximity]:
        """No links: always empty."""
        return []


class UnicycleSimulation(WheeledSimulation):
    """The ideal unicycle (`--sim kinematic` for the husky): the pose follows (v, w) exactly."""

    mode = "kinematic"

    def __init__(self, obstacles: Sequence[Obstacle], start_world: NDArray[np.float64],
                 target_world: NDArray[np.float64]) -> None:
        super().__init__(obstacles, start_world, target_world)
        self._pose = np.array(self._initial_pose)

    def base_pose(self) -> NDArray[np.float64]:
        """Base x [m], y [m], yaw [rad]."""
        return np.copy(self._pose)

    def step(self, command: NDArray[np.float64]) -> None:
        """Drive one timestep at (v [m/s], w [rad/s])."""
        self._pose = unicycle_step(self._pose, command, self.timestep_s)
        for obstacle in self.obstacles:
            obstacle.advance(self.timestep_s)
        self.time_s += self.timestep_s
