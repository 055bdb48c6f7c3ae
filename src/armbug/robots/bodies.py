"""Obstacles as PyBullet bodies: collision and visual shapes for the analytic shapes of core."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.obstacles import BoxObstacle, Obstacle, SphereObstacle
from .base import POINT_BODY_RADIUS_M

OBSTACLE_RGBA = (0.9, 0.1, 0.1, 1.0)
D_MIN_SPHERE_RGBA = (0.9, 0.3, 0.3, 0.25)
POINT_OBSTACLE_VISUAL_RADIUS_M = 0.01
"""Drawn radius of a point obstacle [m], so that it can be seen."""


PLANAR_HEIGHT_M = 1.0
"""A 2-D obstacle stands in the simulation as a block or cylinder this tall [m] on the ground."""


def _shape_args(obstacle: Obstacle, pb: Any, point_radius_m: float) -> tuple[int, dict[str, Any]]:
    if obstacle.dim == 2:
        return _planar_shape_args(obstacle, pb, point_radius_m)
    if isinstance(obstacle, BoxObstacle):
        return pb.GEOM_BOX, {"halfExtents": obstacle.half_extents_m.tolist()}
    if isinstance(obstacle, SphereObstacle):
        return pb.GEOM_SPHERE, {"radius": obstacle.radius_m}
    return pb.GEOM_SPHERE, {"radius": point_radius_m}


def _planar_shape_args(obstacle: Obstacle, pb: Any, point_radius_m: float) -> tuple[int, dict[str, Any]]:
    """A 2-D obstacle's block (box) or vertical cylinder (disc; a point: a thin one)."""
    if isinstance(obstacle, BoxObstacle):
        return pb.GEOM_BOX, {"halfExtents": [*obstacle.half_extents_m.tolist(), 0.5 * PLANAR_HEIGHT_M]}
    radius = obstacle.radius_m if isinstance(obstacle, SphereObstacle) else point_radius_m
    return pb.GEOM_CYLINDER, {"radius": radius, "height": PLANAR_HEIGHT_M}


def body_position_world(obstacle: Obstacle) -> list[float]:
    """Where the obstacle's body stands [m] (3,): a 2-D obstacle on the ground, half its height up."""
    center = np.asarray(obstacle.center_world, dtype=float).tolist()
    return [*center, 0.5 * PLANAR_HEIGHT_M] if obstacle.dim == 2 else center


def create_collision_shape(pb: Any, client_id: int, obstacle: Obstacle) -> int:
    """A PyBullet collision shape for the obstacle (a point: a POINT_BODY_RADIUS_M ball)."""
    geom, args = _shape_args(obstacle, pb, POINT_BODY_RADIUS_M)
    return int(pb.createCollisionShape(geom, physicsClientId=client_id, **args))


def create_visual_shape(pb: Any, client_id: int, obstacle: Obstacle, rgba: tuple[float, ...] = OBSTACLE_RGBA,
                        point_radius_m: float = POINT_OBSTACLE_VISUAL_RADIUS_M) -> int:
    """A PyBullet visual shape for the obstacle (a point: a ball of `point_radius_m` [m])."""
    geom, args = _shape_args(obstacle, pb, point_radius_m)
    if "height" in args:                    # a cylinder's visual shape calls its height `length`
        args["length"] = args.pop("height")
    return int(pb.createVisualShape(geom, rgbaColor=rgba, physicsClientId=client_id, **args))


def create_obstacle_body(pb: Any, client_id: int, obstacle: Obstacle, visual: bool) -> int:
    """A static (mass 0) body for the obstacle at its pose; with a visual shape if `visual`."""
    collision = create_collision_shape(pb, client_id, obstacle)
    visual_id = create_visual_shape(pb, client_id, obstacle) if visual else -1
    return int(pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=collision,
                                  baseVisualShapeIndex=visual_id,
                                  basePosition=body_position_world(obstacle),
                                  baseOrientation=obstacle.orientation_xyzw.tolist(),
                                  physicsClientId=client_id))
