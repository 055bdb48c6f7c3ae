"""The analytic shortest path round a ball as a polyline (the plots' yardstick).

For a point going from A to B outside the open ball (C, r): |AB| straight when the segment misses
the ball, else tangent segment A -> T_a, the great-circle arc T_a -> T_b in the plane through
A, B and C, and tangent segment T_b -> B. Its length is `armbug.geometry.shortest_path_around_ball_m`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..core.geometry import segment_ball_distance_m

ARC_POINTS = 64
"""Vertices on the arc of the polyline."""
COLLINEAR_EPS = 1e-9
WORLD_UP = np.array([0.0, 0.0, 1.0])
"""When A, C and B are collinear every plane through them gives a shortest path: the one holding
the world's up direction (the detour over the top, like the planner's default) is returned."""


def _plane_basis(a_vec: NDArray[np.float64],
                 b_vec: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Orthonormal e1 (along a) and e2 (in the plane of a and b, towards b), each (3,)."""
    e1 = a_vec / np.linalg.norm(a_vec)
    e2 = b_vec - (b_vec @ e1) * e1
    if np.linalg.norm(e2) < COLLINEAR_EPS * max(1.0, float(np.linalg.norm(b_vec))):
        e2 = WORLD_UP - (WORLD_UP @ e1) * e1
        if np.linalg.norm(e2) < COLLINEAR_EPS:
            e2 = np.eye(3)[int(np.argmin(np.abs(e1)))]
            e2 = e2 - (e2 @ e1) * e1
    return e1, e2 / np.linalg.norm(e2)


def shortest_path_polyline(a_world: NDArray[np.float64], b_world: NDArray[np.float64],
                           center_world: NDArray[np.float64],
                           radius_m: float, arc_points: int = ARC_POINTS) -> NDArray[np.float64]:
    """Vertices (N, 3) [m] of the shortest path from a to b outside the ball (c, r): [a, b] when
    the straight segment misses the ball, else a, then `arc_points` vertices along the arc from the
    tangent point T_a to T_b (both included), then b: arc_points + 2 vertices. Ends inside the
    ball are first projected radially to its surface (the path then starts on the sphere), as the
    length formula does."""
    a = np.asarray(a_world, dtype=float)
    b = np.asarray(b_world, dtype=float)
    c = np.asarray(center_world, dtype=float)
    if radius_m <= 0.0 or segment_ball_distance_m(a, b, c) >= radius_m:
        return np.array([a, b])
    a_vec, b_vec = a - c, b - c
    a_len = max(float(np.linalg.norm(a_vec)), radius_m)
    b_len = max(float(np.linalg.norm(b_vec)), radius_m)
    e1, e2 = _plane_basis(a_vec, b_vec)
    theta = math.atan2(float(b_vec @ e2), float(b_vec @ e1))           # angle A C B in [0, pi]
    start = math.acos(min(1.0, radius_m / a_len))                       # tangent point seen from A
    stop = theta - math.acos(min(1.0, radius_m / b_len))                # ... and from B
    stop = max(stop, start)
    angles = np.linspace(start, stop, max(arc_points, 2))
    arc = c + radius_m * (np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2)
    a_on = c + a_len * e1
    b_on = c + b_len * (math.cos(theta) * e1 + math.sin(theta) * e2)
    return np.vstack([a_on if a_len > float(np.linalg.norm(a_vec)) else a, arc,
                      b_on if b_len > float(np.linalg.norm(b_vec)) else b])


def polyline_length_m(points: NDArray[np.float64]) -> float:
    """Sum of segment lengths [m] of a polyline (N, 3)."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(points, dtype=float), axis=0), axis=1)))
