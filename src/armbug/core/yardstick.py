"""The 2-D yardstick: the shortest path of the reference point round the d_min-inflated obstacles.

One disc or point: the closed form, tangent-arc-tangent (core.geometry). Otherwise a visibility
graph: the obstacles are inflated by d_min (shapely's buffer: round corners as polygons of
QUAD_SEGMENTS segments per quarter circle, vertices on the true boundary, so the polygon path is
at most ~0.05 % shorter than the true one), their union taken (touching boxes make one concave
region), and Dijkstra (networkx) runs over start, target and every vertex, joined wherever the
segment stays out of the union's interior. shapely and networkx are the `plane` extra, imported
here only: without them the yardstick of several obstacles is None.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .geometry import shortest_path_around_ball_m
from .obstacles import BoxObstacle, Obstacle, PointObstacle, SphereObstacle

QUAD_SEGMENTS = 16
"""Segments per quarter circle of an inflated corner or disc."""
INTERIOR_SHRINK_M = 1e-7
"""A segment may run along the inflated boundary: only the interior shrunk by this [m] blocks it."""


def _inflated(obstacle: Obstacle, d_min: float, geometry: Any) -> Any:
    """The obstacle grown by d_min [m] as a shapely polygon."""
    center = obstacle.center_world.tolist()
    if isinstance(obstacle, BoxObstacle):
        return geometry.Polygon(obstacle.corners_world().tolist()).buffer(d_min, quad_segs=QUAD_SEGMENTS)
    radius = obstacle.radius_m if isinstance(obstacle, SphereObstacle) else 0.0
    return geometry.Point(center).buffer(radius + d_min, quad_segs=QUAD_SEGMENTS)


def _vertices(region: Any) -> list[tuple[float, float]]:
    polygons = getattr(region, "geoms", [region])
    out: list[tuple[float, float]] = []
    for polygon in polygons:
        for ring in (polygon.exterior, *polygon.interiors):
            out.extend((float(x), float(y)) for x, y in list(ring.coords)[:-1])
    return out


def visibility_shortest_path_m(start: NDArray[np.float64], target: NDArray[np.float64],
                               obstacles: tuple[Obstacle, ...], d_min: float) -> float | None:
    """Shortest path length [m] from start to target outside the d_min-inflated obstacles
    (None without shapely/networkx, or when the target cannot be reached)."""
    try:
        import networkx
        import shapely
        from shapely import geometry
    except ImportError:
        return None
    region = shapely.union_all([_inflated(o, d_min, geometry) for o in obstacles])
    interior = region.buffer(-INTERIOR_SHRINK_M)
    shapely.prepare(interior)
    nodes = [tuple(start.tolist()), tuple(target.tolist()), *_vertices(region)]
    points = np.array(nodes)
    i, j = np.triu_indices(len(nodes), k=1)
    lines = shapely.linestrings(np.stack([points[i], points[j]], axis=1))
    free = ~shapely.intersects(lines, interior)
    graph = networkx.Graph()
    lengths = np.linalg.norm(points[i] - points[j], axis=1)
    graph.add_weighted_edges_from(zip(i[free].tolist(), j[free].tolist(), lengths[free].tolist()))
    try:
        return float(networkx.dijkstra_path_length(graph, 0, 1))
    except (networkx.NetworkXNoPath, networkx.NodeNotFound):
        return None


def planar_shortest_path_m(start: NDArray[np.float64], target: NDArray[np.float64],
                           obstacles: tuple[Obstacle, ...], d_min: float) -> float | None:
    """The 2-D yardstick [m] (module docstring); None for moving obstacles."""
    if any(o.moving for o in obstacles):
        return None
    if len(obstacles) == 1 and isinstance(obstacles[0], (PointObstacle, SphereObstacle)):
        only = obstacles[0]
        return shortest_path_around_ball_m(start, target, only.center_world, only.curvature_radius_m + d_min)
    return visibility_shortest_path_m(start, target, obstacles, d_min)
