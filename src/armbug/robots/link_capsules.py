"""A conservative capsule model of an arm's links, for cheap link-obstacle distances.

Each moving link's collision geometry (the URDF's meshes and primitives, e.g. pybullet_data's
kuka_iiwa/meshes/link_k.stl, plus PyBullet's hull of them) is enclosed by one capsule: axis
along the vertices' principal direction, radius the largest vertex
distance from the axis (plus CAPSULE_PAD_M), the end caps pulled in as far as every vertex
stays inside. A capsule is convex, so it holds the convex hull PyBullet uses for the mesh:
the capsule distance to any obstacle is never more than the mesh distance (tests check this
at many random configurations). The capsules live in a second PyBullet client of their own
(never stepped): `CapsuleArm.proximity_arrays` puts them at q and asks getClosestPoints, which
for capsules costs a fraction of the mesh query. Trial records and the arm-clearance metric
still come from the mesh distances.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core import iiwa
from ..core.capsule_fit import (  # noqa: F401  (re-exported: tests and tools use them here)
    CAPSULE_PAD_M,
    capsule_pair_rows,
    fit_capsule,
    fit_capsules,
    link_collision_vertices,
    read_stl_vertices,
    slab_points,
)
from ..core.obstacles import Obstacle
from ..core.proximity import Capsules, FixedCapsules
from ..core.robot_spec import RobotSpec
from ..core.urdf import read_urdf
from ._pybullet import pb
from .bodies import create_obstacle_body
from .urdf_files import capsule_urdf

__all__ = ["CAPSULE_PAD_M", "CapsuleArm", "Capsules", "fit_capsule", "fit_capsules", "link_capsules",
           "read_stl_vertices", "slab_points"]

QUERY_MAX_M = 5.0
"""getClosestPoints radius that every link answers [m] (larger than the workspace)."""
CAPSULES_PER_LINK = 1
"""Capsules per link, each round one slab of the link's hull. Two per link gained little on
the iiwa (its links are elbows: the cross-section sets the radius; clutter 13/30 reached
instead of 12/30) and cost ~1.7x the query, so one."""


def collision_hull_vertices(client_id: int, robot_id: int, link_index: int) -> np.ndarray:
    """The vertices (k, 3) [m] of the convex hull PyBullet built for a link's collision mesh,
    in the link's URDF frame (getMeshData answers in the link's inertial frame); none for a link
    whose collision geometry is a primitive (a box, cylinder, sphere: its own vertices stand)."""
    _, vertices = pb.getMeshData(robot_id, link_index, physicsClientId=client_id)
    info = pb.getDynamicsInfo(robot_id, link_index, physicsClientId=client_id)
    rotation = np.array(pb.getMatrixFromQuaternion(info[4])).reshape(3, 3)   # inertial -> link
    points = np.asarray(vertices, dtype=float).reshape(-1, 3)          # (0, 3) for a primitive (no mesh data)
    out: np.ndarray = points @ rotation.T + np.asarray(info[3], dtype=float)
    return out


_capsules_cache: dict[tuple[str, str, str], Capsules] = {}
"""The fitted capsules, once per arm and process (data only: no PyBullet client is kept)."""


def link_capsules(client_id: int, robot_id: int, spec: RobotSpec = iiwa.IIWA14) -> Capsules:
    """Per PyBullet link (0..): CAPSULES_PER_LINK capsules in the link's URDF frame whose union
    holds the link's collision geometry (the URDF's meshes and primitives) and PyBullet's hull of
    it, from the arm loaded as `robot_id` in `client_id` (fitted once per arm and process); no
    capsule for a link no controlled joint moves or that has no geometry."""
    key = (spec.name, spec.pybullet_file(), spec.ee_link)
    if key not in _capsules_cache:
        arm = read_urdf(spec.pybullet_file(), spec.ee_link)
        capsules: list[tuple[tuple[np.ndarray, np.ndarray, float], ...]] = []
        for k, count in enumerate(spec.link_joint_count):
            vertices = link_collision_vertices(arm, spec.link_names[k]) if count > 0 else np.zeros((0, 3))
            if vertices.size == 0:
                capsules.append(())
                continue
            hull = collision_hull_vertices(client_id, robot_id, k)
            capsules.append(tuple(fit_capsules(np.vstack([vertices, hull]) if hull.size else vertices,
                                               CAPSULES_PER_LINK)))
        _capsules_cache[key] = tuple(capsules)
    return _capsules_cache[key]


_fixed_cache: dict[tuple[str, str, str], FixedCapsules] = {}


def fixed_link_capsules(spec: RobotSpec) -> FixedCapsules:
    """The capsules holding the collision geometry of the links no joint moves (the root and any
    link fixed to it, e.g. the xArm6's link_base), each in its URDF frame; links without geometry
    left out. Only the self-clearance screen uses them (robots.iiwa.ArmSimulation.self_rows_for_qp):
    a fixed link keeps no clearance from obstacles. A capsule holding every vertex holds their
    convex hull, what PyBullet collides."""
    key = (spec.name, spec.pybullet_file(), spec.ee_link)
    if key not in _fixed_cache:
        arm = read_urdf(spec.pybullet_file(), spec.ee_link)
        fixed = [(-1, arm.root)] + [(k, spec.link_names[k]) for k, c in enumerate(spec.link_joint_count) if c == 0]
        out = []
        for k, name in fixed:
            vertices = link_collision_vertices(arm, name)
            if vertices.size:
                out.append((k, tuple(fit_capsules(vertices, CAPSULES_PER_LINK))))
        _fixed_cache[key] = tuple(out)
    return _fixed_cache[key]


class CapsuleArm:
    """The capsule model (`link_capsules`) in its own (never stepped) PyBullet client, with
    the obstacles."""

    def __init__(self, obstacles: Sequence[Obstacle], contact_distances_m: Sequence[float],
                 capsules: Capsules, spec: RobotSpec = iiwa.IIWA14) -> None:
        self._cid = pb.connect(pb.DIRECT)
        if self._cid < 0:
            raise RuntimeError("could not connect to PyBullet")
        self.robot_id = pb.loadURDF(capsule_urdf(spec, capsules), [0.0, 0.0, 0.0], useFixedBase=True,
                                    physicsClientId=self._cid)
        self.obstacles = list(obstacles)
        self.obstacle_ids = [create_obstacle_body(pb, self._cid, o, visual=False) for o in self.obstacles]
        self._offsets = list(contact_distances_m)
        self._joint_indices = list(spec.joint_indices)
        self._moving = [(body, o) for body, o in zip(self.obstacle_ids, self.obstacles) if o.moving]
        self._queries = list(zip(range(len(self.obstacle_ids)), self.obstacle_ids, self._offsets))
        self._self_pairs = [(a, b) for a, b in spec.self_row_pairs
                            if a >= 0 and capsules[a] and capsules[b]]
        self._self_links = sorted({link for pair in self._self_pairs for link in pair})
        self._capsules = capsules

    def sync(self, q_rad: np.ndarray) -> None:
        """Put the capsules at q [rad] and the obstacle bodies where the obstacles are now."""
        pb.resetJointStatesMultiDof(self.robot_id, self._joint_indices, targetValues=[[v] for v in q_rad.tolist()],
                                    physicsClientId=self._cid)
        for body, obstacle in self._moving:
            pb.resetBasePositionAndOrientation(body, obstacle.center_world.tolist(),
                                                   obstacle.orientation_xyzw.tolist(), physicsClientId=self._cid)

    def proximity_rows(self, q_rad: np.ndarray, within_m: float) -> list[tuple[float, ...]]:
        """Every capsule's closest pair with every obstacle nearer than `within_m` [m] at q, as
        rows (link, obstacle, surface distance [m], point on the capsule (3), point on the
        obstacle (3) [m])."""
        self.sync(q_rad)
        rows: list[tuple[float, ...]] = []
        cid, robot = self._cid, self.robot_id
        for k, body, offset in self._queries:
            rows.extend([(c[3], k, c[8] + offset, *c[5], *c[6]) for c in
                         pb.getClosestPoints(robot, body, within_m - offset, physicsClientId=cid)])
        return rows

    def self_rows(self, q_rad: np.ndarray, within_m: float) -> list[tuple[float, ...]]:
        """As PinocchioCapsuleArm.self_rows, from this client's link frames and numpy's segment
        distances."""
        if not self._self_pairs:
            return []
        self.sync(q_rad)
        states = pb.getLinkStates(self.robot_id, self._self_links, physicsClientId=self._cid)
        world = {}
        for link, state in zip(self._self_links, states):
            rotation = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            a, b, radius = self._capsules[link][0]
            world[link] = (np.asarray(state[4]) + rotation @ a, np.asarray(state[4]) + rotation @ b, radius)
        first = tuple(np.array([world[a][i] for a, _ in self._self_pairs]) for i in range(3))
        second = tuple(np.array([world[b][i] for _, b in self._self_pairs]) for i in range(3))
        distance, on_a, on_b = capsule_pair_rows(first, second)  # type: ignore[arg-type]
        return [(a, b, float(distance[k]), *on_a[k].tolist(), *on_b[k].tolist())
                for k, (a, b) in enumerate(self._self_pairs) if distance[k] < within_m]

    def close(self) -> None:
        """Disconnect this model's client."""
        if self._cid >= 0:
            pb.disconnect(physicsClientId=self._cid)
            self._cid = -1
