"""Link-obstacle distances on the links' convex hulls (Pinocchio forward kinematics, coal GJK).

The URDF's collision meshes, loaded by Pinocchio, become coal convex hulls (qhull): the same
shapes PyBullet collides (it takes an STL's convex hull too), so their distances agree with
PyBullet's mesh query to within HULL_EXCESS_M (coal lands 0.2-1.0 mm above it: PyBullet keeps a
collision margin; tests compare them at random configurations). No PyBullet client: the
forward kinematics and the distances are C++ calls, and a pair whose bounding spheres are
farther apart than asked is never computed, so a planner's validity check costs a fraction of
the PyBullet mesh query. The number of links comes from the URDF, not a constant.

Obstacles are held where `set_obstacles` last put them (moving scenes: call it with the
obstacles where they are, or will be, at the time that is checked).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.obstacles import Obstacle
from .base import contact_distance_m
from .capsule_distances import obstacle_geometry

HULL_EXCESS_M = 0.0015
"""coal's hull distance is at most this much [m] above PyBullet's mesh distance of the same
pair (measured: 0.2-1.0 mm): a hull distance this far beyond a requirement proves the mesh clear."""

EE_MEMO_SIZE = 200_000
"""Configurations whose EE point `HullArm.ee_position_at` remembers (then it starts afresh)."""

_hull_cache: dict[str, tuple[Any, list[tuple[int, Any, Any, np.ndarray, float]]]] = {}
"""Per URDF path: the Pinocchio model and each collision object's (joint, placement, hull,
bounding-sphere centre (3,) in the joint frame [m], radius [m]); built once per process."""


def _hulls(urdf_path: str) -> tuple[Any, list[tuple[int, Any, Any, np.ndarray, float]]]:
    if urdf_path not in _hull_cache:
        import pinocchio as pin

        model = pin.buildModelFromUrdf(urdf_path)
        geometry = pin.buildGeomFromUrdf(model, urdf_path, pin.COLLISION, package_dirs=[os.path.dirname(urdf_path)])
        parts = []
        for g in geometry.geometryObjects:
            g.geometry.buildConvexHull(True, "Qt")
            hull = g.geometry.convex
            points = np.array([g.placement.act(np.asarray(p)) for p in hull.points()])   # (k, 3) in the joint frame
            centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
            radius = float(np.max(np.linalg.norm(points - centre, axis=1)))
            parts.append((int(g.parentJoint), g.placement, hull, centre, radius))
        _hull_cache[urdf_path] = (model, parts)
    return _hull_cache[urdf_path]


def ee_anchor(model: Any, ee_link: str | None) -> tuple[int, np.ndarray]:
    """Where the EE point sits in the Pinocchio model: (joint index, offset (3,) [m] in that
    joint's frame) of the link `ee_link`'s frame origin -- a fixed child of the last joint sits
    past it (the Panda's panda_hand: 0.107 m beyond joint 7). Without a name, or a name the model
    does not hold, the last joint's frame (offset 0)."""
    if ee_link is None or not model.existFrame(ee_link):
        return model.njoints - 1, np.zeros(3)
    frame = model.frames[model.getFrameId(ee_link)]
    return int(frame.parentJoint), np.array(frame.placement.translation, dtype=float)


class HullArm:
    """The arm's link hulls and the obstacles; `link_distances(q, within_m)` per link.

    Link k (0-based, as PyBullet's link index) is the hull attached to joint k + 1; the base
    (joint 0's, fixed) is left out as the mesh checks leave it out. The EE point is the origin of
    the link `ee_link` (ee_anchor; None: the last joint's frame)."""

    def __init__(self, obstacles: Sequence[Obstacle], urdf_path: str, ee_link: str | None = None) -> None:
        import coal
        import pinocchio as pin

        self._pin, self._coal = pin, coal
        self.model, parts = _hulls(urdf_path)
        self.data = self.model.createData()
        links = [part for part in parts if part[0] > 0]
        self.num_links = len(links)
        self._joints = [joint for joint, *_ in links]
        self._placements = np.array([placement.homogeneous for _, placement, *_ in links])     # (L, 4, 4)
        self._shapes = [hull for _, _, hull, *_ in links]
        self._centres = np.array([centre for *_, centre, _ in links])                       # (L, 3), joint frames
        self._radii = np.array([radius for *_, radius in links])                            # (L,)
        self.ee_joint, self._ee_offset = ee_anchor(self.model, ee_link)
        self._ee_offset_zero = not np.any(self._ee_offset)
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        self._ee_memo: dict[bytes, np.ndarray] = {}
        self.set_obstacles(obstacles)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Hold `obstacles` where they are now (shapes, poses, bounding spheres, contact offsets)."""
        self.obstacles = list(obstacles)
        self._obstacle_shapes = []
        for o in self.obstacles:
            shape, pose = obstacle_geometry(self._pin, self._coal, o)
            self._obstacle_shapes.append((shape, self._coal.Transform3s(pose.rotation, pose.translation)))
        self._obstacle_centres = np.array([o.center_world for o in self.obstacles], dtype=float).reshape(-1, 3)
        self._obstacle_radii = np.array([o.bounding_radius_m for o in self.obstacles], dtype=float)
        self._offsets = [contact_distance_m(o) for o in self.obstacles]

    def place(self, q_rad: np.ndarray) -> None:
        """Forward kinematics at q [rad] (n,)."""
        self._pin.forwardKinematics(self.model, self.data, np.asarray(q_rad, dtype=float))

    def ee_position_world(self) -> np.ndarray:
        """The EE point [m] (3,): the EE link's frame origin (PyBullet's EE link frame) after `place`."""
        placement = self.data.oMi[self.ee_joint]
        if self._ee_offset_zero:
            out: np.ndarray = placement.translation.copy()
            return out
        return np.asarray(placement.translation + placement.rotation @ self._ee_offset, dtype=float)

    def ee_position_at(self, q_rad: np.ndarray) -> np.ndarray:
        """The EE point [m] (3,) at q [rad] (n,), read-only: `place` then `ee_position_world`,
        remembered per configuration (the same bits give the same point; planning asks for the
        same states' EE points again and again). Up to EE_MEMO_SIZE configurations are kept."""
        q = np.asarray(q_rad, dtype=float)
        key = q.tobytes()
        out = self._ee_memo.get(key)
        if out is None:
            if len(self._ee_memo) >= EE_MEMO_SIZE:
                self._ee_memo.clear()
            self.place(q)
            out = self.ee_position_world()
            out.flags.writeable = False
            self._ee_memo[key] = out
        return out

    def ee_point_and_jacobian(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """At q [rad] (n,): the EE point [m] (3,) and its linear Jacobian (3, n) [m/rad] in the
        world frame (the hulls placed at q too)."""
        pin = self._pin
        pin.computeJointJacobians(self.model, self.data, np.asarray(q_rad, dtype=float))
        joint_jac = pin.getJointJacobian(self.model, self.data, self.ee_joint, pin.LOCAL_WORLD_ALIGNED)
        jac: np.ndarray = joint_jac[:3]
        if not self._ee_offset_zero:                 # v_point = v_joint + w x r, r the offset in the world
            r = self.data.oMi[self.ee_joint].rotation @ self._ee_offset
            jac = jac - np.cross(r, joint_jac[3:].T).T
        return self.ee_position_world(), jac

    def link_distances(self, within_m: float) -> np.ndarray:
        """Per link (num_links,), the smallest hull distance [m] to any obstacle surface after
        `place`; inf where every obstacle's bounding sphere is `within_m` [m] or farther."""
        out = np.full(self.num_links, np.inf)
        if not self.obstacles:
            return out
        frames = np.array([self.data.oMi[joint].homogeneous for joint in self._joints])       # (L, 4, 4)
        centres = np.einsum("lij,lj->li", frames[:, :3, :3], self._centres) + frames[:, :3, 3]  # (L, 3)
        gaps = (np.linalg.norm(centres[:, None, :] - self._obstacle_centres[None], axis=2)
                - self._radii[:, None] - self._obstacle_radii[None])                          # (L, m)
        coal, request, result = self._coal, self._request, self._result
        last, tf = -1, None
        for k, j in np.argwhere(gaps < within_m).tolist():
            if k != last:
                pose = frames[k] @ self._placements[k]
                tf, last = coal.Transform3s(pose[:3, :3], pose[:3, 3]), k
            shape, tf_obstacle = self._obstacle_shapes[j]
            result.clear()
            d = coal.distance(self._shapes[k], tf, shape, tf_obstacle, request, result) + self._offsets[j]
            if d < out[k]:
                out[k] = d
        return out
