"""The arm's own link meshes as PyBullet collides them, without PyBullet: the self-clearance
rows of the QP (control.constraints.SelfClearance) from Pinocchio + coal on the URDF.

PyBullet collides a link's mesh as its convex hull grown by a collision margin
(PYBULLET_MESH_MARGIN_M, URDF import's default). Here each collision mesh of the URDF
(`pinocchio.buildGeomFromUrdf`, COLLISION) becomes coal's convex hull of its distinct vertices
(`coal.Convex.convexHull`), and a pair's distance is coal's less both margins: PyBullet's
`getClosestPoints` to ~3e-5 m (tests/test_avoider_self_rows.py). coal's
`buildConvexRepresentation` is not used: on these STL meshes (a duplicated vertex) its GJK stops
at wrong supports, up to 7 cm too far. Only the pairs the trial asks (`RobotSpec.self_row_pairs`)
are kept, and a pair's meshes are measured only when its screening capsules (never nearer
than the hulls) come within the rows' radius (`arm_model.PinocchioArm.self_rows`).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..core.robot_spec import pybullet_data_dir
from .robot_model import RobotModel

PYBULLET_MESH_MARGIN_M = 0.001
"""The collision margin PyBullet's URDF import gives a mesh's convex hull [m] (Bullet's
gUrdfDefaultCollisionMargin): its surface lies this far outside the hull."""


def _convex_hull(coal: Any, bvh: Any) -> Any:
    """coal's convex hull (coal.Convex) of a loaded mesh's distinct vertices [m], mesh frame."""
    vertices = np.unique(np.asarray(bvh.vertices(), dtype=float), axis=0)
    return coal.Convex.convexHull([v for v in vertices], False, None)


class SelfMeshes:
    """The collision geometry of the links in the arm's self-row pairs, as convex hulls, with
    one coal pair per geometry pair of every link pair (`pairs[i]` the pair indices of
    `link_pairs[i]`)."""

    def __init__(self, pin: Any, coal: Any, model: Any, robot: RobotModel) -> None:
        spec = robot.spec
        dirs = [os.path.dirname(robot.urdf_path), pybullet_data_dir()]
        urdf_geometry = pin.buildGeomFromUrdf(model, robot.urdf_path, pin.GeometryType.COLLISION, package_dirs=dirs)
        link_index = {name: k for k, name in enumerate(spec.link_names)}
        link_index[spec.root_link] = -1
        wanted = {link for pair in spec.self_row_pairs for link in pair}
        geometry = pin.GeometryModel()
        self.margins_m: list[float] = []
        """Per geometry object: how far PyBullet's surface lies outside it [m]."""
        by_link: dict[int, list[int]] = {}
        for obj in urdf_geometry.geometryObjects:
            link = link_index.get(model.frames[obj.parentFrame].name)
            if link is None or link not in wanted:
                continue
            shape = obj.geometry
            is_mesh = type(shape).__name__.startswith("BVHModel")
            if is_mesh:
                shape = _convex_hull(coal, shape)
            by_link.setdefault(link, []).append(len(self.margins_m))
            obj.geometry = shape
            geometry.addGeometryObject(obj)
            self.margins_m.append(PYBULLET_MESH_MARGIN_M if is_mesh else 0.0)
        self.link_pairs: list[tuple[int, int]] = []
        self.pairs: list[list[int]] = []
        for a, b in spec.self_row_pairs:
            if a not in by_link or b not in by_link:
                continue
            first = len(geometry.collisionPairs)
            for ga in by_link[a]:
                for gb in by_link[b]:
                    geometry.addCollisionPair(pin.CollisionPair(ga, gb))
            self.link_pairs.append((a, b))
            self.pairs.append(list(range(first, len(geometry.collisionPairs))))
        self.geometry: Any = geometry
        self.geometry_data: Any = pin.GeometryData(geometry)
        self._pin = pin

    def update_placements(self, model: Any, data: Any) -> None:
        """Place the meshes at the joint placements of the last forward kinematics (`data`)."""
        self._pin.updateGeometryPlacements(model, data, self.geometry, self.geometry_data)

    def row(self, i: int, within_m: float) -> tuple[float, ...] | None:
        """`link_pairs[i]`'s nearest geometry pair as PyBullet sees it, if nearer than `within_m`
        [m]: (link a, link b, distance [m], point on a (3), point on b (3) [m], unit normal from b
        to a (3)), world frame, at the last `update_placements`; None when farther."""
        pin, geometry, geometry_data = self._pin, self.geometry, self.geometry_data
        best: tuple[float, int, Any] | None = None
        for p in self.pairs[i]:
            result = pin.computeDistance(geometry, geometry_data, p)
            pair = geometry.collisionPairs[p]
            d = result.min_distance - self.margins_m[pair.first] - self.margins_m[pair.second]
            if best is None or d < best[0]:
                best = (d, p, result)
        if best is None or best[0] >= within_m:
            return None
        d, p, result = best
        pair = geometry.collisionPairs[p]
        b_to_a = -np.asarray(result.normal, dtype=float)          # coal's normal points from a to b
        on_a = np.asarray(result.getNearestPoint1(), dtype=float) - self.margins_m[pair.first] * b_to_a
        on_b = np.asarray(result.getNearestPoint2(), dtype=float) + self.margins_m[pair.second] * b_to_a
        a, b = self.link_pairs[i]
        return (a, b, d, *on_a.tolist(), *on_b.tolist(), *b_to_a.tolist())
