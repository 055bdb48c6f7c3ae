"""The simulation protocol the trial loop calls, whatever the robot.

A simulation owns its robot and its copy of the obstacles; each `step` it takes the
command the controller produced (joint velocities [rad/s] for an arm, the reference point's
velocity [m/s] for the ideal point) and advances one timestep. It knows nothing of planners.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..core.iiwa import RobotSpec
from ..core.obstacles import Obstacle, PointObstacle
from ..core.proximity import LinkProximity

TIMESTEP_S = 1.0 / 240.0
"""Physics and control period [s] (PyBullet's default, the seed's setting)."""
POINT_BODY_RADIUS_M = 0.002
"""Radius of the tiny sphere standing in for a point obstacle in PyBullet [m]."""


def contact_distance_m(obstacle: Obstacle) -> float:
    """Surface distance [m] at which a robot touches the obstacle's simulated body: a point
    obstacle stands in as a POINT_BODY_RADIUS_M ball, every other shape is its own body."""
    return POINT_BODY_RADIUS_M if isinstance(obstacle, PointObstacle) else 0.0


class Simulation(ABC):
    """A robot whose reference point (the end effector) is driven by a command each `step`."""

    mode: str
    num_joints: int
    timestep_s: float = TIMESTEP_S
    spec: RobotSpec | None = None
    """The robot's joint limits and facts (None: no joints)."""
    base_world: NDArray[np.float64] = np.zeros(3)
    """Where the robot stands in the world frame [m] (planners may steer away from it)."""
    command_kind: str = "velocity"
    """What `step` takes: "velocity" (joint velocities [rad/s], or the point's velocity [m/s])
    or "unicycle" (forward speed [m/s], yaw rate [rad/s]; see robots.wheeled)."""
    robot: str = "iiwa"
    """The robot's name in result.json ("iiwa", "husky" or "point")."""

    def __init__(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = [o.clone() for o in obstacles]
        self.contact_distances_m = [contact_distance_m(o) for o in self.obstacles]
        self.time_s = 0.0

    @abstractmethod
    def ee_position_world(self) -> NDArray[np.float64]:
        """End-effector position in the world frame [m], shape (3,)."""

    @abstractmethod
    def ee_jacobian_world(self) -> NDArray[np.float64]:
        """Linear velocity Jacobian of the end-effector point, world frame, (3, num_joints) [m/rad]."""

    @abstractmethod
    def joint_positions_rad(self) -> NDArray[np.float64]:
        """Joint positions [rad], shape (num_joints,)."""

    @abstractmethod
    def joint_velocities_rad_s(self) -> NDArray[np.float64]:
        """Joint velocities [rad/s], shape (num_joints,)."""

    @abstractmethod
    def step(self, command: NDArray[np.float64]) -> None:
        """Advance one timestep: joint velocities [rad/s] for the arm, EE velocity [m/s] for the point."""

    @abstractmethod
    def arm_proximities(self, within_m: float = 0.0) -> list[LinkProximity]:
        """Closest pairs between robot links and obstacles: all nearer than `within_m` [m] and
        at least each obstacle's closest one (the point robot: none)."""

    def point_jacobians_at_world(self, link_indices: NDArray[np.intp],
                                 points_world: NDArray[np.float64]) -> NDArray[np.float64]:
        """Linear Jacobians (m, 3, num_joints) of m points (m, 3) [m], each fixed to its link."""
        raise NotImplementedError(f"{type(self).__name__} has no links")

    def close(self) -> None:
        """Release the simulation's resources."""

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
