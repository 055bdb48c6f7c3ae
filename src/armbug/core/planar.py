"""Planar bases: unicycle kinematics, wheel speeds, the reference point, and the clearance of a
rectangular footprint (a wheeled robot's body seen from above) from 2-D obstacles.

Footprint clearance is exact for convex shapes: a disc's or a point's distance to the rectangle is the rectangle's
distance to its centre (minus the radius); two rectangles that do not overlap are nearest at a
corner of one of them, so the smallest corner-to-rectangle distance both ways is their
distance (negative when a corner lies inside).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .obstacles import BoxObstacle, Obstacle, SphereObstacle

STRAIGHT_YAW_RATE_RAD_S = 1e-9
"""Below this yaw rate [rad/s] a unicycle step is a straight line."""


def footprint_box(pose: NDArray[np.float64], half_length_m: float, half_width_m: float) -> BoxObstacle:
    """The footprint of a base at pose (x [m], y [m], yaw [rad]) as a 2-D box."""
    return BoxObstacle(np.array(pose[:2], dtype=float), half_extents_m=np.array([half_length_m, half_width_m]),
                       yaw_rad=float(pose[2]))


def footprint_clearance_m(body: BoxObstacle, obstacle: Obstacle) -> float:
    """Distance [m] between a 2-D footprint box and a 2-D obstacle's surface (negative: overlap)."""
    if isinstance(obstacle, BoxObstacle):
        one = min(obstacle.surface_distance_m(c) for c in body.corners_world())
        other = min(body.surface_distance_m(c) for c in obstacle.corners_world())
        return min(one, other)
    radius = obstacle.radius_m if isinstance(obstacle, SphereObstacle) else 0.0
    return body.surface_distance_m(obstacle.center_world) - radius


def reference_point_world(pose: NDArray[np.float64], ahead_m: float) -> NDArray[np.float64]:
    """The point ahead_m [m] ahead of a base at pose (x [m], y [m], yaw [rad]) along its heading, (2,)."""
    return np.array([pose[0] + ahead_m * math.cos(pose[2]), pose[1] + ahead_m * math.sin(pose[2])])


def unicycle_step(pose: NDArray[np.float64], u: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """The pose after dt [s] at constant (v [m/s], w [rad/s]): the exact arc (a line when w = 0)."""
    x, y, yaw = (float(p) for p in pose)
    v, w = float(u[0]), float(u[1])
    if abs(w) < STRAIGHT_YAW_RATE_RAD_S:
        return np.array([x + v * dt_s * math.cos(yaw), y + v * dt_s * math.sin(yaw), yaw])
    yaw_next = yaw + w * dt_s
    return np.array([x + v / w * (math.sin(yaw_next) - math.sin(yaw)),
                     y - v / w * (math.cos(yaw_next) - math.cos(yaw)), yaw_next])


def wheel_speeds_rad_s(u: NDArray[np.float64], track_m: float, wheel_radius_m: float) -> tuple[float, float]:
    """(left, right) wheel speeds [rad/s] of (v [m/s], w [rad/s]) for a track [m] and wheel radius [m]."""
    v, w = float(u[0]), float(u[1])
    return (v - 0.5 * w * track_m) / wheel_radius_m, (v + 0.5 * w * track_m) / wheel_radius_m
