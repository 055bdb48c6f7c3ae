"""Whether the links' convex hulls keep their margins from every obstacle: one C++ call per configuration.

The same hulls as robots/hull_distances.py (the URDF's collision meshes as coal convex hulls)
and the obstacles go into one Pinocchio geometry model, every link paired with every obstacle,
plus a tiny ball (EE_POINT_RADIUS_M) at the EE point (the EE link's frame origin,
hull_distances.ee_anchor) paired with every obstacle. A *margin
level* is a GeometryData whose pairs carry coal security margins: link k against obstacle j
collides when their distance is below the level's margin of link k (less the obstacle's contact
offset), the EE ball when the EE point is nearer than the level's EE-point margin.
`clear(level, q)` is one `pinocchio.computeCollisions` call through a dynamic-AABB-tree
broadphase (coal's; boxes inflated by the pairs' margins) -- forward kinematics, placements,
GJK on the pairs whose boxes meet, stopping at the first collision -- a fraction of
`HullArm.link_distances` (its Python-side frame reads and transforms):
benchmarks/clearance_check_cost.py.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.obstacles import Obstacle
from .base import contact_distance_m
from .capsule_distances import obstacle_geometry
from .hull_distances import _hulls, ee_anchor

EE_POINT_RADIUS_M = 1e-4
"""The EE point is checked as a ball this small [m] (its radius added back to the margins)."""


class HullMargins:
    """See the module docstring. Levels are made by `level(...)`; obstacles held where
    `set_obstacles` last put them (every level follows)."""

    def __init__(self, obstacles: Sequence[Obstacle], urdf_path: str, ee_link: str | None = None) -> None:
        import coal
        import pinocchio as pin

        self._pin, self._coal = pin, coal
        self.model, parts = _hulls(urdf_path)
        self.data = self.model.createData()
        self._links = [(joint, placement, hull) for joint, placement, hull, *_ in parts if joint > 0]
        self.num_links = len(self._links)
        self._ee_joint, self._ee_offset = ee_anchor(self.model, ee_link)
        self._levels: list[tuple[Any, Any, np.ndarray, float]] = []
        self._pools: dict[int, Any] = {}
        """Per level, its one-manager broadphase pool for `clear_batch` (built when first asked)."""
        self.set_obstacles(obstacles)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Hold `obstacles` where they are now (the geometry model rebuilt, every level's margins kept)."""
        pin, coal = self._pin, self._coal
        self.obstacles = list(obstacles)
        geometry = pin.GeometryModel()
        for k, (joint, placement, hull) in enumerate(self._links):
            geometry.addGeometryObject(pin.GeometryObject(f"link_{k}_hull", joint, placement, hull))
        geometry.addGeometryObject(pin.GeometryObject("ee_point", self._ee_joint, pin.SE3(np.eye(3), self._ee_offset),
                                                      coal.Sphere(EE_POINT_RADIUS_M)))
        first = self.num_links + 1
        for j, obstacle in enumerate(self.obstacles):
            shape, pose = obstacle_geometry(pin, coal, obstacle)
            geometry.addGeometryObject(pin.GeometryObject(f"obstacle_{j}", 0, pose, shape))
        self._pair_keys: list[tuple[int, float]] = []        # (link index or -1 for the EE point, offset [m])
        for k in range(self.num_links + 1):
            for j, obstacle in enumerate(self.obstacles):
                geometry.addCollisionPair(pin.CollisionPair(k, first + j))
                self._pair_keys.append((k if k < self.num_links else -1, contact_distance_m(obstacle)))
        self.geometry = geometry
        self._pools = {}
        levels, self._levels = self._levels, []
        for *_, link_margins_m, ee_point_margin_m in levels:
            self._levels.append(self._make_level(link_margins_m, ee_point_margin_m))

    def _make_level(self, link_margins_m: np.ndarray, ee_point_margin_m: float) -> tuple[Any, Any, np.ndarray, float]:
        """(geometry data, its broadphase manager, the margins) of a level."""
        data = self._geometry_data(link_margins_m, ee_point_margin_m)
        manager = self._pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, self.geometry, data)
        return data, manager, link_margins_m, ee_point_margin_m

    def _geometry_data(self, link_margins_m: np.ndarray, ee_point_margin_m: float) -> Any:
        data = self._pin.GeometryData(self.geometry)
        self._set_margins(data, link_margins_m, ee_point_margin_m)
        return data

    def _set_margins(self, data: Any, link_margins_m: np.ndarray, ee_point_margin_m: float) -> None:
        """Every pair's security margin in `data` (a GeometryData of self.geometry) for a level's margins [m]."""
        for request, (link, offset) in zip(data.collisionRequests, self._pair_keys):
            need = ee_point_margin_m + EE_POINT_RADIUS_M if link < 0 else float(link_margins_m[link])
            request.security_margin = need - offset
            request.num_max_contacts = 1
            request.enable_contact = False

    def level(self, link_margins_m: np.ndarray, ee_point_margin_m: float) -> int:
        """A new margin level: per link (num_links,) [m], and the EE point's [m]; its index."""
        margins = np.array(link_margins_m, dtype=float).reshape(self.num_links)
        self._levels.append(self._make_level(margins, float(ee_point_margin_m)))
        return len(self._levels) - 1

    def set_level(self, index: int, link_margins_m: np.ndarray, ee_point_margin_m: float) -> None:
        """Change level `index`'s margins [m]."""
        margins = np.array(link_margins_m, dtype=float).reshape(self.num_links)
        self._levels[index] = self._make_level(margins, float(ee_point_margin_m))
        pool = self._pools.get(index)
        if pool is not None:                 # the pool's broadphase reads the margins at each query
            for data in pool.getGeometryDatas():
                self._set_margins(data, margins, float(ee_point_margin_m))

    def clear(self, index: int, q_rad: np.ndarray) -> bool:
        """Whether at q [rad] (n,) every link hull and the EE point keep level `index`'s margins."""
        manager = self._levels[index][1]
        return not self._pin.computeCollisions(self.model, self.data, manager, q_rad, True)

    def prepare_batch(self, index: int) -> None:
        """Build level `index`'s broadphase pool for `clear_batch` now (a scene's setup, like the
        levels themselves; it is kept when the level's margins change)."""
        if index not in self._pools:
            pool = self._pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self.model, self.geometry, 1)
            _, _, link_margins_m, ee_point_margin_m = self._levels[index]
            for data in pool.getGeometryDatas():
                self._set_margins(data, link_margins_m, ee_point_margin_m)
            self._pools[index] = pool

    def clear_batch(self, index: int, q_rad: np.ndarray) -> np.ndarray:
        """`clear(index, q)` of every row of q [rad] (k, n), (k,) bool: one C++ call for the batch
        (`pinocchio.computeCollisionsInParallel` on one thread through a broadphase pool whose
        pairs carry the level's margins: the same pairs, margins and GJK, so the same answers,
        without a Python round trip per configuration)."""
        self.prepare_batch(index)
        batch = np.asfortranarray(np.asarray(q_rad, dtype=float).T)
        collides = self._pin.computeCollisionsInParallel(1, self._pools[index], batch, True, False)
        out: np.ndarray = ~np.asarray(collides, dtype=bool)
        return out
