"""The suites in another arm's workspace: the write-up's scenarios are drawn for the iiwa; for an
arm with another reach they are mapped about the shoulders,

    p' = s_arm + k Rz(yaw) (p - s_iiwa),    k = reach_arm / reach_iiwa,

every length (d_min, radii, half extents, speeds) scaled by k and every orientation turned by
the yaw. The map is a similarity: a scenario solvable by the iiwa's geometry stays one of the
same shape, at the arm's size, on the side of it the arm's data file names (`[workspace]`). A
plain URDF's suites are turned to the side its home posture faces and centred on its sampled
workspace (s_arm is then `RobotSpec.workspace_anchor_m`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from .obstacles import BoxObstacle, Obstacle, PointObstacle, SphereObstacle
from .robot_spec import RobotSpec, named_robot
from .scenario import Scenario


def _quat_multiply(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a * b for quaternions [x, y, z, w]."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


class WorkspaceMap:
    """The similarity taking the iiwa's workspace to `spec`'s (see the module docstring)."""

    def __init__(self, spec: RobotSpec, reference: RobotSpec | None = None) -> None:
        ref = named_robot("iiwa") if reference is None else reference
        self.scale = spec.reach_m / ref.reach_m
        self.yaw_rad = spec.workspace_yaw_rad - ref.workspace_yaw_rad
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        self.rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.quat_xyzw = np.array([0.0, 0.0, math.sin(0.5 * self.yaw_rad), math.cos(0.5 * self.yaw_rad)])
        self.from_m = ref.shoulder_world_m if ref.workspace_anchor_m is None else ref.workspace_anchor_m
        self.to_m = spec.shoulder_world_m if spec.workspace_anchor_m is None else spec.workspace_anchor_m

    @property
    def identity(self) -> bool:
        return self.scale == 1.0 and self.yaw_rad == 0.0 and bool(np.all(self.from_m == self.to_m))

    def point(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """A position [m] mapped."""
        out: NDArray[np.float64] = self.to_m + self.scale * (self.rotation @ (np.asarray(p) - self.from_m))
        return out

    def vector(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """A velocity [m/s] (or any free vector) mapped: turned and scaled."""
        out: NDArray[np.float64] = self.scale * (self.rotation @ np.asarray(v))
        return out

    def obstacle(self, o: Obstacle) -> Obstacle:
        """The obstacle mapped (its position, size, velocity and orientation)."""
        center, velocity = self.point(o.center_world), self.vector(o.velocity_world)
        if isinstance(o, SphereObstacle):
            return dataclasses.replace(o, center_world=center, velocity_world=velocity,
                                       radius_m=self.scale * o.radius_m)
        if isinstance(o, BoxObstacle):
            return dataclasses.replace(o, center_world=center, velocity_world=velocity,
                                       half_extents_m=self.scale * o.half_extents_m,
                                       quat_xyzw=_quat_multiply(self.quat_xyzw, o.orientation_xyzw))
        if isinstance(o, PointObstacle):
            return dataclasses.replace(o, center_world=center, velocity_world=velocity)
        raise TypeError(f"cannot map {type(o).__name__}")

    def scenario(self, scenario: Scenario) -> Scenario:
        """The scenario mapped (a 2-D scenario is returned as it is)."""
        if scenario.dim != 3 or self.identity:
            return scenario
        return Scenario(name=scenario.name, seed=scenario.seed, start=self.point(scenario.start),
                        target=self.point(scenario.target), d_min=self.scale * scenario.d_min,
                        obstacles=tuple(self.obstacle(o) for o in scenario.obstacles),
                        target_orientation=scenario.target_orientation)
