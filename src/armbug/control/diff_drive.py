"""Differential-drive (unicycle) control by feedback linearisation about a point ahead of the axle.

The reference point p = (x, y) + b (cos yaw, sin yaw) of a unicycle with forward speed v and
yaw rate w moves with

    p_dot = [[cos yaw, -b sin yaw], [sin yaw, b cos yaw]] [v, w],

a matrix that is invertible for b > 0, so any planar velocity of p can be commanded:

    v = cos yaw vx + sin yaw vy,   w = (-sin yaw vx + cos yaw vy) / b.

(v, w) are then scaled down together (the direction kept) to the forward speed and turn-rate
limits (core.planar.wheel_speeds_rad_s then splits them into wheel speeds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.planar import reference_point_world


@dataclass(frozen=True)
class DiffDriveController:
    """Planar velocity of the reference point [m/s] -> (forward speed [m/s], yaw rate [rad/s])."""

    ahead_m: float              # b, reference point ahead of the axle [m]
    max_speed_m_s: float        # forward speed limit [m/s]
    max_yaw_rate_rad_s: float   # turn-rate limit [rad/s]

    def reference_point(self, pose: NDArray[np.float64]) -> NDArray[np.float64]:
        """p [m], shape (2,), of a base pose (x [m], y [m], yaw [rad])."""
        return reference_point_world(pose, self.ahead_m)

    def command(self, pose: NDArray[np.float64], v_ref_world: NDArray[np.float64]) -> NDArray[np.float64]:
        """(v [m/s], w [rad/s]) that moves p with v_ref [m/s] (2,), scaled into the limits."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        vx, vy = float(v_ref_world[0]), float(v_ref_world[1])
        v = c * vx + s * vy
        w = (-s * vx + c * vy) / self.ahead_m
        scale = min(1.0, self.max_speed_m_s / max(abs(v), 1e-12), self.max_yaw_rate_rad_s / max(abs(w), 1e-12))
        return np.array([scale * v, scale * w])
