"""The arm without a simulator: Pinocchio kinematics and Jacobians, coal capsule distances,
Pinocchio inverse dynamics, all on the robot's URDF (`robot_model.RobotModel`).

One `update(q)` per control step computes the joint placements and Jacobians once
(`computeJointJacobians`), the EE frame and its 6 x n Jacobian, and every capsule-obstacle
distance (`computeDistances`, coal in C++). The capsules and the obstacles' coal shapes are
the PyBullet trial's (robots.capsule_distances), so the pairs it reports are that trial's
to the last bits (tests/test_avoider.py). `self_rows` gives the QP's self-clearance rows on the
link meshes (self_meshes, convex hulls as PyBullet collides them), measuring a pair only when
it may have come near since its last measurement (a bound on how fast its distance can shrink
with the joints' motion). Pinocchio and coal are the `dynamics` extra.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..core.errors import InputError
from ..core.obstacles import BoxObstacle, Obstacle, SphereObstacle
from ..robots.base import contact_distance_m
from ..robots.capsule_distances import capsule_placement, obstacle_geometry, obstacle_pose, pinocchio_available
from .robot_model import RobotModel
from .self_meshes import SelfMeshes

FloatArray = npt.NDArray[np.float64]

SELF_BOUND_TOLERANCE_M = 1e-5
"""`self_rows` measures a pair again while its distance bound is within this much [m] of the
radius asked: coal's GJK answers to about this (its warm start moves a distance by < 1e-5 m)."""
GRAVITY_M_S2 = 9.81
"""Gravity along -z [m/s^2] of `torque` (the dynamic simulation's)."""


def _shape_key(obstacle: Obstacle) -> tuple[Any, ...]:
    """What fixes an obstacle's coal shape (not its pose): its type and sizes [m]."""
    if isinstance(obstacle, BoxObstacle):
        return ("box", *obstacle.half_extents_m.tolist())
    if isinstance(obstacle, SphereObstacle):
        return ("sphere", obstacle.radius_m)
    return (obstacle.type_name,)


class PinocchioArm:
    """The arm's Pinocchio model, its capsules as coal shapes and the obstacles round it."""

    def __init__(self, robot: RobotModel, self_rows: bool = False) -> None:
        if not pinocchio_available():
            raise InputError("extra", "the Avoider needs Pinocchio >= 3.4 with coal: pip install 'armbug[dynamics]'")
        import coal
        import pinocchio as pin

        self._pin, self._coal = pin, coal
        self.robot = robot
        self.model: Any = pin.buildModelFromUrdf(robot.urdf_path)
        self.model.gravity.linear = np.array([0.0, 0.0, -GRAVITY_M_S2])
        self.data: Any = self.model.createData()
        self._dynamics_data: Any = self.model.createData()
        self.num_joints = int(self.model.nv)
        if self.num_joints != robot.spec.num_joints:
            raise InputError("robot", f"{robot.urdf_path} has {self.num_joints} joints, its spec "
                                      f"{robot.spec.num_joints}")
        self._ee_frame = int(self.model.getFrameId(robot.ee_frame))
        self._link_joint_count = np.array((*robot.spec.link_joint_count, 0))     # [-1]: the root
        self._ee_placement: Any = self.data.oMf[self._ee_frame]     # a reference: follows every update
        self._world_aligned = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._capsules: list[tuple[int, Any, Any]] = []          # (link index, placement, shape)
        for link, link_capsules in enumerate(robot.capsules):
            for a, b, radius in link_capsules:
                placement, length = capsule_placement(pin, a, b)
                self._capsules.append((link, placement, coal.Capsule(float(radius), length)))
        self._self_meshes: SelfMeshes | None = SelfMeshes(pin, coal, self.model, robot) if self_rows else None
        """The self-row pairs' meshes (`self_rows`: built now, else at the first `self_rows` call;
        a controller without self rows never loads them)."""
        self._self_motion_rad = 0.0
        """The joints' motion [rad] (the sum of |dq| over the joints) summed over the `self_rows`
        calls so far."""
        self._self_q: list[float] | None = None
        """q [rad] at the last `self_rows` call."""
        self._self_measured_at: list[float] = []
        """Per self-row pair: `_self_motion_rad` when its meshes were last measured."""
        self._self_due: list[float] = []
        """Per self-row pair: measure it again once `_self_motion_rad` passes this [rad]."""
        self._self_floor_m = math.nan
        """The radius plus tolerance [m] the dues were computed for."""
        self.obstacles: list[Obstacle] = []
        self._shape_keys: list[tuple[Any, ...]] | None = None     # None: no geometry built yet
        self._pairs: list[tuple[int, int, float, Any]] = []
        self._q = np.zeros(self.num_joints)
        self._q_floats: list[float] | None = None
        """The q [rad] of the last `update` while it still holds (None: the obstacles moved since)."""
        self._q_list: list[float] = self._q.tolist()
        """The q [rad] of the last `update` (`_q`'s floats)."""
        self._jac_6: FloatArray = np.zeros((6, self.num_joints))
        self._jac_linear, self._jac_angular = self._jac_6[:3], self._jac_6[3:]     # views, made once
        self._nearest_m: float | None = None
        self.set_obstacles([])

    # -- obstacles --------------------------------------------------------------------------
    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """The obstacles from now on: new shapes rebuild the geometry model, the same shapes at
        new poses only move it (the cheap path a moving workcell takes every step)."""
        keys = [_shape_key(o) for o in obstacles]
        self.obstacles = list(obstacles)
        self._q_floats = None
        if keys != self._shape_keys:
            self._build_geometry()
            self._shape_keys = keys
        else:
            first = len(self._capsules)
            for k, obstacle in enumerate(self.obstacles):
                self.geometry.geometryObjects[first + k].placement = obstacle_pose(self._pin, obstacle)

    def _build_geometry(self) -> None:
        pin = self._pin
        geometry = pin.GeometryModel()
        for g, (link, placement, shape) in enumerate(self._capsules):
            frame = self.model.frames[self.model.getFrameId(self.robot.spec.link_names[link])]
            geometry.addGeometryObject(pin.GeometryObject(f"link_{link + 1}_capsule_{g}", frame.parentJoint,
                                                          frame.placement * placement, shape))
        first = len(self._capsules)
        for k, obstacle in enumerate(self.obstacles):
            shape, pose = obstacle_geometry(pin, self._coal, obstacle)
            geometry.addGeometryObject(pin.GeometryObject(f"obstacle_{k}", 0, pose, shape))
        pairs: list[tuple[int, int, float]] = []
        for g, (link, _, _) in enumerate(self._capsules):
            for k, obstacle in enumerate(self.obstacles):
                geometry.addCollisionPair(pin.CollisionPair(g, first + k))
                pairs.append((link, k, contact_distance_m(obstacle)))
        self.geometry: Any = geometry
        self.geometry_data: Any = pin.GeometryData(geometry)
        results = list(self.geometry_data.distanceResults)      # views: refreshed by every call
        self._pairs = [(link, k, offset, result) for (link, k, offset), result in zip(pairs, results)]

    # -- one control step -------------------------------------------------------------------
    def update(self, q_rad: FloatArray, q_floats: list[float] | None = None) -> None:
        """Kinematics, the EE Jacobian and every capsule-obstacle distance at q [rad] (n,) (nothing
        to do when q and the obstacles are those of the last call); q_floats, when given, is
        q_rad.tolist()."""
        if q_floats is None:
            q_floats = q_rad.tolist()
        if q_floats == self._q_floats:
            return
        self._q_floats = self._q_list = q_floats
        pin, model, data = self._pin, self.model, self.data
        self._q[:] = q_rad
        self._nearest_m = None
        pin.computeJointJacobians(model, data, self._q)
        pin.updateFramePlacement(model, data, self._ee_frame)
        self._jac_6[:] = pin.getFrameJacobian(model, data, self._ee_frame, self._world_aligned)
        if self._pairs:
            pin.updateGeometryPlacements(model, data, self.geometry, self.geometry_data)
            pin.computeDistances(self.geometry, self.geometry_data)

    def link_capsules_world(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The links' capsules at the last `update`'s q in the world frame: link indices (k,), ends
        a (k, 3) and b (k, 3) [m], radii (k,) [m] (control.swept's LinkCapsules)."""
        k = len(self._capsules)
        links = np.array([c[0] for c in self._capsules], dtype=np.intp)
        radii = np.array([float(c[2].radius) for c in self._capsules])
        ends_a, ends_b = np.zeros((k, 3)), np.zeros((k, 3))
        if not self._pairs:                                   # no obstacle: placements not kept up
            self._pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
        for g, (_, _, shape) in enumerate(self._capsules):
            placement = self.geometry_data.oMg[g]
            half = float(shape.halfLength) * placement.rotation[:, 2]
            ends_a[g] = placement.translation - half
            ends_b[g] = placement.translation + half
        return links, ends_a, ends_b, radii

    def ee_position_world(self) -> FloatArray:
        """The EE point [m] (3,) at the last `update`'s q (a copy)."""
        return np.array(self._ee_placement.translation)

    def ee_jacobian_world(self) -> FloatArray:
        """Linear Jacobian (3, n) [m/rad] of the EE point, world frame (a view, valid until
        the next `update`)."""
        return self._jac_linear

    def ee_jacobian_6_world(self) -> FloatArray:
        """[linear; angular] Jacobian (6, n) of the EE, world-aligned (a view, valid until the next
        `update`)."""
        return self._jac_6

    def ee_angular_jacobian_world(self) -> FloatArray:
        """Angular Jacobian (3, n) of the EE link: its columns the joint axes in world (a view)."""
        return self._jac_angular

    def point_jacobians_at_world(self, link_indices: FloatArray, points_world: FloatArray) -> FloatArray:
        """Linear Jacobians (m, 3, n) of m points (m, 3) [m] fixed to their links (m,): joint j
        moves p at a_j x (p - o_j) = J_ee[:, j] + a_j x (p - x_ee); joints past a point's link
        do not move it. The cross products written out (np.cross's own formula, its bits; it
        costs ~10x more in its broadcasting set-up)."""
        jac_ee, axes = self._jac_6[:3], self._jac_6[3:]                     # (3, n), (3, n)
        r = np.asarray(points_world) - self.ee_position_world()              # (m, 3)
        ax, ay, az = axes                                                   # (n,) each
        rx, ry, rz = r[:, 0:1], r[:, 1:2], r[:, 2:3]                        # (m, 1) each
        cross = np.stack((ay * rz - az * ry, az * rx - ax * rz, ax * ry - ay * rx), axis=1)   # (m, 3, n)
        counts = self._link_joint_count[np.asarray(link_indices, dtype=int)]          # (m,) joints moving each
        moves = np.arange(self.num_joints)[None, :] < counts[:, None]                  # (m, n)
        out: FloatArray = (jac_ee[None] + cross) * moves[:, None, :]
        return out

    def proximity_rows(self, within_m: float) -> list[tuple[float, ...]]:
        """Every capsule's closest pair with every obstacle nearer than `within_m` [m] at the last
        `update`'s q, as rows (link, obstacle, surface distance [m] (coal's plus the obstacle's
        contact offset), point on the capsule (3), point on the obstacle (3) [m])."""
        rows: list[tuple[float, ...]] = []
        nearest = math.inf
        for link, k, offset, result in self._pairs:
            distance = result.min_distance + offset
            if distance < nearest:
                nearest = distance
            if distance < within_m:
                rows.append((link, k, distance, *result.getNearestPoint1().tolist(),
                             *result.getNearestPoint2().tolist()))
        self._nearest_m = nearest
        return rows

    def self_rows(self, within_m: float) -> list[tuple[float, ...]]:
        """The arm's self-row pairs (`RobotSpec.self_row_pairs`) nearer than `within_m` [m] on its
        link meshes as PyBullet collides them (self_meshes) at the last `update`'s q: rows (link a,
        link b, distance [m], point on a (3), point on b (3) [m], unit normal from b to a (3)),
        world frame, in the pairs' order (the trial's `ArmSimulation.self_rows_for_qp`).

        A pair's meshes are measured only when they may have come within `within_m`: since its
        last measurement (distance d_0) the joints moved by M [rad] (the sum of |dq|, summed over
        the calls), and its distance is at least d_0 - lever M (SelfMeshes.lever_m), so while that
        is >= within_m + SELF_BOUND_TOLERANCE_M its row would be None anyway (`_self_due_at`: the
        motion up to which that holds)."""
        if self._self_meshes is None:
            self._self_meshes = SelfMeshes(self._pin, self._coal, self.model, self.robot)
        meshes = self._self_meshes
        q = self._q_list
        count = len(meshes.link_pairs)
        if self._self_q is None or len(self._self_due) != count:
            self._self_measured_at = [0.0] * count
            self._self_due = [-math.inf] * count
            meshes.last_distance_m = [-math.inf] * count
        else:
            self._self_motion_rad += sum(map(abs, map(operator.sub, q, self._self_q)))   # the sum of |dq|, in order
        self._self_q = q
        floor_m = within_m + SELF_BOUND_TOLERANCE_M
        due = self._self_due
        if floor_m != self._self_floor_m:                       # another radius: the bounds anew
            self._self_floor_m = floor_m
            for i in range(count):
                due[i] = self._self_due_at(i, floor_m)
        motion = self._self_motion_rad
        placed = False
        rows: list[tuple[float, ...]] = []
        for i, due_rad in enumerate(due):
            if motion <= due_rad:
                continue
            if not placed:
                meshes.update_placements(self.model, self.data)
                placed = True
            row = meshes.row(i, within_m)
            self._self_measured_at[i] = motion
            due[i] = self._self_due_at(i, floor_m)
            if row is not None:
                rows.append(row)
        return rows

    def _self_due_at(self, i: int, floor_m: float) -> float:
        """The joints' summed motion [rad] up to which self-row pair i cannot come within floor_m
        [m] of the other link: its last distance less lever x the motion since stays >= floor_m
        (-inf: measure it at the next call)."""
        assert self._self_meshes is not None
        slack_m = self._self_meshes.last_distance_m[i] - floor_m
        lever = self._self_meshes.lever_m[i]
        if not slack_m >= 0.0 or not math.isfinite(lever):
            return -math.inf
        return math.inf if lever == 0.0 else self._self_measured_at[i] + slack_m / lever

    def arm_clearance_m(self) -> float:
        """The smallest capsule-obstacle surface distance [m] at the last `update` (inf: no obstacle)."""
        if self._nearest_m is None:
            self._nearest_m = min([result.min_distance + offset for _, _, offset, result in self._pairs],
                                  default=math.inf)
        return self._nearest_m

    # -- dynamics -----------------------------------------------------------------------------
    def inverse_dynamics(self, q_rad: FloatArray, qd_rad_s: FloatArray, qdd_rad_s2: FloatArray) -> FloatArray:
        """tau = M(q) qdd + C(q, qd) qd + g(q) (n,) [N m] (Pinocchio's RNEA; joint damping excluded)."""
        return np.array(self._pin.rnea(self.model, self._dynamics_data, q_rad, qd_rad_s, qdd_rad_s2))
