"""The arm's own link meshes as PyBullet collides them, without PyBullet: the self-clearance
rows of the QP (control.constraints.SelfClearance) from Pinocchio + coal on the URDF.

PyBullet collides a link's mesh as its convex hull grown by a collision margin
(PYBULLET_MESH_MARGIN_M, URDF import's default). Here each collision mesh of the URDF
(`pinocchio.buildGeomFromUrdf`, COLLISION) becomes coal's convex hull of its distinct vertices
(`coal.Convex.convexHull`), and a pair's distance is coal's less both margins: PyBullet's
`getClosestPoints` to ~3e-5 m (tests/test_avoider_self_rows.py). coal's
`buildConvexRepresentation` is not used: on these STL meshes (a duplicated vertex) its GJK stops
at wrong supports, up to 7 cm too far. Only the pairs the trial asks (`RobotSpec.self_row_pairs`)
are kept, and a pair's meshes are measured only when they may have come within the rows' radius
since they were last measured: a pair's distance shrinks by at most `lever_m` per radian of
joint motion (`arm_model.PinocchioArm.self_rows`).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from ..core.robot_spec import pybullet_data_dir
from .robot_model import RobotModel

PYBULLET_MESH_MARGIN_M = 0.001
"""The collision margin PyBullet's URDF import gives a mesh's convex hull [m] (Bullet's
gUrdfDefaultCollisionMargin): its surface lies this far outside the hull."""


REVOLUTE_PREFIX = "JointModelR"
"""Pinocchio's one-axis revolute joints' short names start so (RX, RY, RZ, RevoluteUnaligned; the
continuous ones, RUB*, have nq = 2 and are excluded by that)."""


def _lever_m(model: Any, fixed: Any, moving: Any) -> float:
    """How far [m] any point of the geometry object `moving` can move relative to `fixed` per
    radian of motion of the joints between them (their sum of |dq|): the largest distance from
    any of those joints' origins to a point of `moving`, bounded by the chain's joint offsets
    plus the shape's bounding sphere in its joint's frame (triangle inequality, whatever the
    configuration). inf when `fixed`'s joint is not an ancestor of `moving`'s, or a joint between
    is not a one-axis revolute joint (no bound then: the pair is measured every call)."""
    path: list[int] = []
    j = moving.parentJoint
    while j != fixed.parentJoint:
        if j == 0:
            return math.inf
        path.append(j)
        j = model.parents[j]
    for k in path:
        joint = model.joints[k]
        if joint.nq != 1 or not joint.shortname().startswith(REVOLUTE_PREFIX):
            return math.inf
    shape = moving.geometry
    shape.computeLocalAABB()
    extent = float(np.linalg.norm(moving.placement.act(np.asarray(shape.aabb_center, dtype=float)))) \
        + float(shape.aabb_radius)
    offsets = sum(float(np.linalg.norm(model.jointPlacements[k].translation)) for k in path[:-1])
    return offsets + extent if path else 0.0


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
        objects = geometry.geometryObjects
        self.lever_m: list[float] = []
        """Per link pair: its distance shrinks by at most this [m] per radian of joint motion (the
        sum of |dq| over every joint bounds the joints between the two links' motion)."""
        for pair_ids in self.pairs:
            levers = []
            for p in pair_ids:
                first_obj, second_obj = objects[geometry.collisionPairs[p].first], \
                    objects[geometry.collisionPairs[p].second]
                levers.append(min(_lever_m(model, first_obj, second_obj), _lever_m(model, second_obj, first_obj)))
            self.lever_m.append(max(levers, default=math.inf))
        self.last_distance_m: list[float] = [-math.inf] * len(self.pairs)
        """Per link pair: its distance [m] at its last `row` call (-inf: never measured)."""
        self._pair_margins = [[(p, self.margins_m[geometry.collisionPairs[p].first],
                                self.margins_m[geometry.collisionPairs[p].second]) for p in pair_ids]
                              for pair_ids in self.pairs]
        """Per link pair: (collision pair index, margin of its first, of its second object [m])."""
        self.geometry: Any = geometry
        self.geometry_data: Any = pin.GeometryData(geometry)
        self._pin = pin

    def update_placements(self, model: Any, data: Any) -> None:
        """Place the meshes at the joint placements of the last forward kinematics (`data`)."""
        self._pin.updateGeometryPlacements(model, data, self.geometry, self.geometry_data)

    def row(self, i: int, within_m: float) -> tuple[float, ...] | None:
        """`link_pairs[i]`'s nearest geometry pair as PyBullet sees it, if nearer than `within_m`
        [m]: (link a, link b, distance [m], point on a (3), point on b (3) [m], unit normal from b
        to a (3)), world frame, at the last `update_placements`; None when farther. The pair's
        distance is kept in `last_distance_m[i]` either way (floats, not numpy: the same arithmetic,
        elementwise)."""
        compute, geometry, geometry_data = self._pin.computeDistance, self.geometry, self.geometry_data
        pair_margins = self._pair_margins[i]
        if len(pair_margins) == 1:                                # one geometry pair: it is the nearest
            p, margin_a, margin_b = pair_margins[0]
            result = compute(geometry, geometry_data, p)
            best_d = result.min_distance - margin_a - margin_b
        else:
            best_d, best = math.inf, None
            for p, margin_a, margin_b in pair_margins:
                found = compute(geometry, geometry_data, p)
                d = found.min_distance - margin_a - margin_b
                if best is None or d < best_d:
                    best_d, best = d, (found, margin_a, margin_b)
            if best is None:
                self.last_distance_m[i] = best_d
                return None
            result, margin_a, margin_b = best
        self.last_distance_m[i] = best_d
        if best_d >= within_m:
            return None
        n0, n1, n2 = result.normal.tolist()                       # coal's normal points from a to b
        m0, m1, m2 = -n0, -n1, -n2                                # b to a
        a0, a1, a2 = result.getNearestPoint1().tolist()
        b0, b1, b2 = result.getNearestPoint2().tolist()
        a, b = self.link_pairs[i]
        return (a, b, best_d, a0 - margin_a * m0, a1 - margin_a * m1, a2 - margin_a * m2,
                b0 + margin_b * m0, b1 + margin_b * m1, b2 + margin_b * m2, m0, m1, m2)
