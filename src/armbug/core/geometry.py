"""Task-space geometry: shortest paths around a ball, segment tests, random rotations."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def segment_ball_distance_m(a_world: NDArray[np.float64], b_world: NDArray[np.float64],
                            center_world: NDArray[np.float64]) -> float:
    """Distance [m] from a ball centre to the segment a-b."""
    ab = b_world - a_world
    denom = float(ab @ ab)
    s = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((center_world - a_world) @ ab) / denom))
    return float(np.linalg.norm(a_world + s * ab - center_world))


def shortest_path_around_ball_m(a_world: NDArray[np.float64], b_world: NDArray[np.float64],
                                center_world: NDArray[np.float64], radius_m: float) -> float:
    """Length [m] of the shortest path from a to b that stays outside the open ball (c, r).

    |ab| when the segment misses the ball, else the two tangent segments plus the arc between
    the tangent points: sqrt(a^2 - r^2) + sqrt(b^2 - r^2) + r (theta - acos(r/a) - acos(r/b)).
    Points inside the ball are projected to its surface first (the path starts there).
    """
    a_vec = np.asarray(a_world, float) - center_world
    b_vec = np.asarray(b_world, float) - center_world
    a = max(float(np.linalg.norm(a_vec)), radius_m)
    b = max(float(np.linalg.norm(b_vec)), radius_m)
    if segment_ball_distance_m(a_vec, b_vec, np.zeros(a_vec.shape[0])) >= radius_m:
        return float(np.linalg.norm(b_vec - a_vec))
    cos_theta = float(a_vec @ b_vec) / (np.linalg.norm(a_vec) * np.linalg.norm(b_vec))
    theta = math.acos(min(1.0, max(-1.0, cos_theta)))
    arc = theta - math.acos(radius_m / a) - math.acos(radius_m / b)
    return (math.sqrt(a * a - radius_m * radius_m) + math.sqrt(b * b - radius_m * radius_m)
            + radius_m * max(arc, 0.0))


def quat_xyzw_to_matrix(quat_xyzw: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) of a unit quaternion [x, y, z, w]."""
    x, y, z, w = quat_xyzw
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def random_quaternion_xyzw(rng: np.random.Generator) -> NDArray[np.float64]:
    """A unit quaternion [x, y, z, w] drawn uniformly (Shoemake's method)."""
    u1, u2, u3 = rng.random(3)
    s1, s2 = math.sqrt(1.0 - u1), math.sqrt(u1)
    return np.array([s1 * math.sin(2 * math.pi * u2), s1 * math.cos(2 * math.pi * u2),
                     s2 * math.sin(2 * math.pi * u3), s2 * math.cos(2 * math.pi * u3)])


def random_rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    """A rotation matrix (3, 3) drawn uniformly from SO(3)."""
    return quat_xyzw_to_matrix(random_quaternion_xyzw(rng))


def random_unit_perpendicular(axis: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """A unit vector perpendicular to the unit vector `axis`, uniform in angle."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    angle = rng.uniform(0.0, 2.0 * math.pi)
    return math.cos(angle) * e1 + math.sin(angle) * e2
