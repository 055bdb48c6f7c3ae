"""The capsule model's link-obstacle distances from Pinocchio and coal: one call per step.

The same capsules as robots.link_capsules (one per link, fitted round the link's mesh and
PyBullet's hull of it, in the link's URDF frame) become coal capsules attached to the iiwa's
joints in a Pinocchio model of the same URDF; the obstacles become coal spheres and boxes
fixed in the world. `pinocchio.computeDistances` then does the forward kinematics and every
capsule-obstacle distance in C++ in one call (~3.5 us for 7 links x 2 obstacles); the answer is
read from result objects kept from the first step. The whole query, rows included, costs
about half of the same query through a second PyBullet client (measured ~9 against ~16 us
with one obstacle, ~22 against ~43 us with three). coal's capsule-sphere distance is
analytic; capsule-box is GJK to its default tolerance (1e-6), and lands at or below
PyBullet's capsule answer (PyBullet's GJK stops up to ~0.7 mm outside): it stays
conservative against the meshes (tests check it at many random configurations).

Pinocchio and coal come with the `dynamics` extra (package `pin`; coal is Pinocchio's collision
library from 3.4 on, PINOCCHIO_WITH_COAL); without them, or with an older Pinocchio, the
capsules are queried through PyBullet (`link_capsules.CapsuleArm`), the same model and arrays.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core import iiwa
from ..core.obstacles import BoxObstacle, Obstacle, SphereObstacle
from ..core.proximity import Capsules, FixedCapsules
from ..core.robot_spec import RobotSpec
from .base import POINT_BODY_RADIUS_M
from .urdf_files import loadable_urdf

Z_AXIS = np.array([0.0, 0.0, 1.0])
"""coal's capsule axis in its own frame."""
PINOCCHIO_WITH_COAL = (3, 4)
"""The first Pinocchio release built on coal (before: hpp-fcl, whose shapes coal's are not)."""


def pinocchio_available() -> bool:
    """True when Pinocchio >= PINOCCHIO_WITH_COAL and coal import (the `dynamics` extra)."""
    try:
        import coal  # noqa: F401
        import pinocchio
    except ImportError:
        return False
    version = tuple(int(part) for part in re.findall(r"\d+", str(pinocchio.__version__))[:2])
    return version >= PINOCCHIO_WITH_COAL


_model_cache: dict[str, Any] = {}
"""Each arm's Pinocchio model, built once per process (the geometry differs per scenario)."""


def _arm_model(pin: Any, spec: RobotSpec) -> Any:
    path = loadable_urdf(spec)
    if path not in _model_cache:
        _model_cache[path] = pin.buildModelFromUrdf(path)
    return _model_cache[path]


def capsule_placement(pin: Any, a: np.ndarray, b: np.ndarray) -> tuple[Any, float]:
    """The SE3 placing coal's capsule (axis z, centred) from a (3,) to b (3,) [m] in the link
    frame, and its axis length [m]."""
    d = b - a
    length = float(np.linalg.norm(d))
    rotation = np.eye(3) if length == 0.0 else pin.Quaternion.FromTwoVectors(Z_AXIS, d / length).matrix()
    return pin.SE3(rotation, 0.5 * (a + b)), length


def obstacle_geometry(pin: Any, coal: Any, obstacle: Obstacle) -> tuple[Any, Any]:
    """coal's shape for the obstacle (a point: a POINT_BODY_RADIUS_M ball, as in PyBullet) and
    its world pose (SE3)."""
    if isinstance(obstacle, BoxObstacle):
        shape = coal.Box(*(2.0 * obstacle.half_extents_m).tolist())
    elif isinstance(obstacle, SphereObstacle):
        shape = coal.Sphere(float(obstacle.radius_m))
    else:
        shape = coal.Sphere(POINT_BODY_RADIUS_M)
    return shape, obstacle_pose(pin, obstacle)


def obstacle_pose(pin: Any, obstacle: Obstacle) -> Any:
    """The obstacle's world pose as an SE3 (its orientation quaternion is x, y, z, w; normalised,
    as PyBullet does with the body's)."""
    x, y, z, w = obstacle.orientation_xyzw.tolist()
    rotation = pin.Quaternion(w, x, y, z).normalized().matrix()
    return pin.SE3(rotation, np.asarray(obstacle.center_world, dtype=float).copy())


class PinocchioCapsuleArm:
    """The capsule model (`link_capsules.link_capsules`) and the obstacles as a Pinocchio
    geometry model: every capsule paired with every obstacle; the same interface as
    link_capsules.CapsuleArm."""

    def __init__(self, obstacles: Sequence[Obstacle], contact_distances_m: Sequence[float],
                 capsules: Capsules, spec: RobotSpec = iiwa.IIWA14,
                 fixed: FixedCapsules = ()) -> None:
        import coal
        import pinocchio as pin

        self._pin = pin
        self.model = _arm_model(pin, spec)
        self.data = self.model.createData()
        geometry = pin.GeometryModel()
        capsule_links: list[int] = []

        def add_capsules(kind: str, link: int, link_capsules: Sequence[Any]) -> None:
            """The link's capsules (link -1: the root link) on its frame's parent joint."""
            frame = self.model.frames[self.model.getFrameId(spec.root_link if link < 0 else spec.link_names[link])]
            for a, b, radius in link_capsules:
                placement, length = capsule_placement(pin, a, b)
                geometry.addGeometryObject(pin.GeometryObject(f"{kind}_{link + 1}_capsule", frame.parentJoint,
                                                              frame.placement * placement,
                                                              coal.Capsule(float(radius), length)))
                capsule_links.append(link)

        for link, link_capsules in enumerate(capsules):
            add_capsules("link", link, link_capsules)
        n_link_capsules = len(capsule_links)
        for link, link_capsules in fixed:
            add_capsules("fixed", link, link_capsules)
        self.obstacles = list(obstacles)
        first_obstacle = len(capsule_links)
        for k, obstacle in enumerate(self.obstacles):
            shape, pose = obstacle_geometry(pin, coal, obstacle)
            geometry.addGeometryObject(pin.GeometryObject(f"obstacle_{k}", 0, pose, shape))
        pairs: list[tuple[int, int, float]] = []
        for g, link in enumerate(capsule_links[:n_link_capsules]):      # the fixed links': self pairs only
            for k, offset in enumerate(contact_distances_m):
                geometry.addCollisionPair(pin.CollisionPair(g, first_obstacle + k))
                pairs.append((link, k, float(offset)))
        first_self = len(pairs)
        by_link = {link: g for g, link in enumerate(capsule_links)}
        self_pairs = [(la, lb) for la, lb in spec.self_row_pairs if la in by_link and lb in by_link]
        for la, lb in self_pairs:
            geometry.addCollisionPair(pin.CollisionPair(by_link[la], by_link[lb]))
        self.geometry = geometry
        self.geometry_data = pin.GeometryData(geometry)
        results = list(self.geometry_data.distanceResults)     # views: refreshed by every call
        self._pairs = [(link, k, offset, result) for (link, k, offset), result in zip(pairs, results)]
        self._self_pairs = [(a, b, result) for (a, b), result in zip(self_pairs, results[first_self:])]
        self._synced: np.ndarray | None = None
        self._moving = [(first_obstacle + k, o) for k, o in enumerate(self.obstacles) if o.moving]
        self._q = np.zeros(spec.num_joints)

    def sync(self, q_rad: np.ndarray) -> None:
        """Put the capsules at q [rad] and the obstacles where they are now (distances computed)."""
        for index, obstacle in self._moving:
            self.geometry.geometryObjects[index].placement = obstacle_pose(self._pin, obstacle)
        self._q[:] = q_rad
        self._pin.computeDistances(self.model, self.data, self.geometry, self.geometry_data, self._q)
        self._synced = self._q.copy()

    def self_rows(self, q_rad: np.ndarray, within_m: float) -> list[tuple[float, ...]]:
        """The capsules of the arm's link pairs that can meet (`RobotSpec.self_row_pairs`) nearer
        than `within_m` [m] at q: rows (link a, link b, distance [m], point on a (3), point on b (3)
        [m]); the distances of the last `sync` when q is the same."""
        if self._synced is None or not np.array_equal(self._synced, q_rad) or self._moving:
            self.sync(q_rad)
        rows: list[tuple[float, ...]] = []
        for a, b, result in self._self_pairs:
            if result.min_distance < within_m:
                rows.append((a, b, result.min_distance, *result.getNearestPoint1().tolist(),
                             *result.getNearestPoint2().tolist()))
        return rows

    def proximity_rows(self, q_rad: np.ndarray, within_m: float) -> list[tuple[float, ...]]:
        """Every capsule's closest pair with every obstacle nearer than `within_m` [m] at q, as
        rows (link, obstacle, surface distance [m] (coal's plus the obstacle's contact offset),
        point on the capsule (3), point on the obstacle (3) [m])."""
        self.sync(q_rad)
        rows: list[tuple[float, ...]] = []
        for link, k, offset, result in self._pairs:
            distance = result.min_distance + offset
            if distance < within_m:
                rows.append((link, k, distance, *result.getNearestPoint1().tolist(),
                             *result.getNearestPoint2().tolist()))
        return rows

    def close(self) -> None:
        """Nothing to release (no PyBullet client); for the CapsuleArm interface."""
