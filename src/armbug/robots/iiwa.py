"""A serial arm (a `RobotSpec`: the iiwa by default) in its own PyBullet client: `dynamic` (velocity
motors) or `kinematic` (q += qdot dt).

Every `ArmSimulation` owns its own PyBullet client (never the global default client) and
passes `physicsClientId` to every call. Obstacles are bodies that are sensed, not felt.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import pybullet_data  # type: ignore[import-untyped, unused-ignore]

from ..core import iiwa
from ..core.errors import InputError
from ..core.obstacles import Obstacle
from ..core.proximity import CAPSULE_BACKENDS, LinkProximity, pair_table_arrays
from ..core.robot_spec import RobotSpec
from ._pybullet import pb
from .base import Simulation
from .bodies import D_MIN_SPHERE_RGBA, create_obstacle_body
from .capsule_distances import PinocchioCapsuleArm, pinocchio_available
from .link_capsules import CapsuleArm, fixed_link_capsules, link_capsules
from .urdf_files import loadable_urdf

GRAVITY_M_S2 = 9.81
CLOSEST_POINTS_QUERY_M = 5.0
"""Search radius for getClosestPoints [m]: larger than the workspace, so every link answers."""
ARM_REACH_M = 1.5
"""More than any point of the iiwa can be from its base [m] (0.36 + 0.42 + 0.40 + flange); another
arm adds its own reach beyond 1.2 m."""
SELF_QUERY_M = 0.1
"""Non-adjacent link pairs farther apart than this [m] count as clear (self-clearance metric)."""
PROXIMITY_MOTION_MARGIN_M = 0.01
"""Query radius beyond last step's closest distance [m]: more than a pair separates in one
1/240 s step (a few mm), so the repeat over the whole workspace is rare; small, because every
link whose bounding box comes within the radius costs a mesh-distance query (~6 us each)."""


def _rows_to_array(rows: Sequence[Sequence[float]]) -> np.ndarray:
    """PyBullet's Jacobian, a tuple of 3 row tuples, as a (3, n) array: one flat conversion
    (~0.6 us less than numpy's nested one at 3 x 7), the same numbers."""
    r0, r1, r2 = rows
    return np.array(tuple(r0) + tuple(r1) + tuple(r2), dtype=float).reshape(3, -1)


class IdleWorlds:
    """This process's idle PyBullet worlds (a client with the iiwa loaded), by simulation class and
    mode, for the next simulation to take instead of connecting and loading the URDF again: a
    world costs ~24 ms to build (loadURDF's convex hulls) against ~0.01 ms to reset, a fifth of a
    seed-suite trial. A closed simulation hands its world back with its obstacle bodies removed;
    the next one resets the joints and adds its own obstacles, and the trial is bit-identical to
    one in a new world (tests/test_sim.py). At most MAX_IDLE_WORLDS per key are kept."""

    def __init__(self) -> None:
        self._idle: dict[tuple[str, ...], list[tuple[int, int]]] = {}
        self._pid = os.getpid()

    def _mine(self) -> None:
        """A forked child starts with no idle worlds: the parent's clients are not its own to share."""
        if self._pid != os.getpid():
            self._idle, self._pid = {}, os.getpid()

    def take(self, key: tuple[str, ...]) -> tuple[int, int] | None:
        """An idle (client id, robot id) for `key`, or None."""
        self._mine()
        worlds = self._idle.get(key)
        return worlds.pop() if worlds else None

    def give(self, key: tuple[str, ...], client_id: int, robot_id: int) -> bool:
        """Keep the world for reuse; False (the caller disconnects it) when enough are kept."""
        self._mine()
        worlds = self._idle.setdefault(key, [])
        if len(worlds) >= MAX_IDLE_WORLDS:
            return False
        worlds.append((client_id, robot_id))
        return True


MAX_IDLE_WORLDS = 2
"""Idle worlds kept per (simulation class, mode) in one process (a trial uses one at a time)."""
IDLE_WORLDS = IdleWorlds()
"""The process's idle worlds (worlds, not a default client: every call still names its client)."""


class ArmSimulation(Simulation):
    """An arm (`spec`, default the iiwa) in its own PyBullet client; `dynamic` (velocity motors) or
    `kinematic` (q += qdot dt)."""

    num_joints = iiwa.NUM_JOINTS
    spec: RobotSpec = iiwa.IIWA14
    actuation = "velocity"
    """What `step` takes: joint velocities [rad/s] (the torque-actuated subclass: torques [N m])."""
    urdf_flags = 0
    """loadURDF flags: none, PyBullet's default (inertias recomputed from the collision meshes)."""
    capsule_backend = "auto"
    """One of CAPSULE_BACKENDS (set on an instance before the first capsule query)."""

    def __init__(self, obstacles: Sequence[Obstacle], mode: str = "dynamic", gui: bool = False,
                 q_init_rad: np.ndarray | None = None, spec: RobotSpec | None = None) -> None:
        if mode not in ("dynamic", "kinematic"):
            raise InputError("sim", f"unknown arm simulation mode {mode!r}; use dynamic or kinematic")
        super().__init__(obstacles)
        if spec is not None:
            self.spec = spec
        self.num_joints = self.spec.num_joints
        self.robot = self.spec.name
        self.mode = mode
        self.gui = gui
        self._world_key = (type(self).__name__, mode, self.spec.name, self.spec.pybullet_file(), self.spec.ee_link)
        reused = None if gui else IDLE_WORLDS.take(self._world_key)
        if reused is not None:
            self._cid, self.robot_id = reused
        else:
            self._cid, self.robot_id = self._new_world(mode, gui)
        spec = self.spec
        self._joint_indices = list(spec.joint_indices)
        self._zeros = [0.0] * spec.num_joints
        self._forces = (iiwa.JOINT_EFFORT_NM if spec.motor_force_n_m is None else spec.motor_force_n_m).tolist()
        self._ee_link = spec.ee_link_index
        counts = np.array((*spec.link_joint_count, 0))                  # [-1]: the root
        self._link_joint_count = counts
        self._base_links = {k for k, c in enumerate(spec.link_joint_count) if c == 0}
        """Links no joint moves (a base link below the first joint): reported as the root, -1."""
        # calculateJacobian's localPosition is in the link's URDF frame (checked against finite
        # differences of getLinkState's worldLinkFramePosition in the tests): the EE point is 0.
        self._ee_point_in_link = [0.0, 0.0, 0.0]
        self.obstacle_ids = [self._add_obstacle_body(o) for o in self.obstacles]
        self._moving = [(body, o) for body, o in zip(self.obstacle_ids, self.obstacles) if o.moving]
        """The bodies of the obstacles that move (a static one is never checked again)."""
        self._query_radius_m = [CLOSEST_POINTS_QUERY_M] * len(self.obstacles)
        self._capsules: CapsuleArm | PinocchioCapsuleArm | None = None
        self.capsule_backend_used: str | None = None
        self._capsule_backend: str | None = None
        self._self_screened: frozenset[tuple[int, int]] | None = None
        self._world_capsules: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        """`link_capsules_world`'s capsules in their links' frames (fitted on first use)."""
        """The self-row pairs the capsule model holds (both links have a capsule)."""
        """Which backend answered the capsule queries ("pinocchio" or "pybullet"; None: none asked)."""
        self.reset(spec.home_q_rad if q_init_rad is None else q_init_rad)

    def _new_world(self, mode: str, gui: bool) -> tuple[int, int]:
        """A new PyBullet client with the arm loaded: (client id, robot body id)."""
        cid = int(pb.connect(pb.GUI if gui else pb.DIRECT))
        if cid < 0:
            raise RuntimeError("could not connect to PyBullet")
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        pb.setTimeStep(self.timestep_s, physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -GRAVITY_M_S2 if mode == "dynamic" else 0.0, physicsClientId=cid)
        robot_id = int(pb.loadURDF(loadable_urdf(self.spec), [0.0, 0.0, 0.0], useFixedBase=True,
                                   flags=self.urdf_flags, physicsClientId=cid))
        names = [pb.getJointInfo(robot_id, j, physicsClientId=cid)[12].decode()
                 for j in range(pb.getNumJoints(robot_id, physicsClientId=cid))]
        if self.spec.link_names and tuple(names) != self.spec.link_names:
            pb.disconnect(physicsClientId=cid)
            raise RuntimeError(f"PyBullet orders {self.spec.urdf}'s links {names}, not {list(self.spec.link_names)}")
        return cid, robot_id

    # -- set-up ---------------------------------------------------------------------------
    def _add_obstacle_body(self, obstacle: Obstacle) -> int:
        cid = self._cid
        body = create_obstacle_body(pb, cid, obstacle, visual=self.gui)
        # Obstacles are sensed, not felt: no contact forces (getClosestPoints still answers),
        # so a touch is seen as a collision instead of being pushed apart by the solver.
        for link in range(-1, len(self.spec.link_joint_count)):
            pb.setCollisionFilterPair(self.robot_id, body, link, -1, 0, physicsClientId=cid)
        return body

    def add_marker_sphere(self, center_world: np.ndarray, radius_m: float,
                          rgba: tuple[float, float, float, float] = D_MIN_SPHERE_RGBA) -> int:
        """A visual-only sphere (no collision), e.g. the translucent d_min boundary."""
        visual = pb.createVisualShape(pb.GEOM_SPHERE, radius=radius_m, rgbaColor=rgba,
                                      physicsClientId=self._cid)
        return int(pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=-1,
                                      baseVisualShapeIndex=visual,
                                      basePosition=np.asarray(center_world).tolist(),
                                      physicsClientId=self._cid))

    @property
    def client_id(self) -> int:
        """The PyBullet client this simulation owns."""
        return int(self._cid)

    def reset(self, q_rad: np.ndarray, qd_rad_s: np.ndarray | None = None) -> None:
        """Teleport the arm to q [rad] with velocities qd [rad/s] (default zero)."""
        q = np.asarray(q_rad, dtype=float)
        qd = np.zeros(self.num_joints) if qd_rad_s is None else np.asarray(qd_rad_s, dtype=float)
        pb.resetJointStatesMultiDof(self.robot_id, self._joint_indices,
                                    targetValues=[[v] for v in q],
                                    targetVelocities=[[v] for v in qd],
                                    physicsClientId=self._cid)
        self._q: np.ndarray = q.copy()
        self._qd: np.ndarray = qd.copy()
        self._tau_applied: np.ndarray = np.full(self.num_joints, np.nan)
        self._ee_cache: tuple[np.ndarray, np.ndarray] | None = None
        self._ee_orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0)
        self._ee_angular_rows: Sequence[Sequence[float]] = ()
        self._ee_axes_cache: np.ndarray | None = None

    # -- state ----------------------------------------------------------------------------
    def _read_joint_state(self) -> None:
        self._ee_cache = None
        q, qd, _, tau = zip(*pb.getJointStates(self.robot_id, self._joint_indices, physicsClientId=self._cid))
        self._q = np.array(q)
        self._qd = np.array(qd)
        self._tau_applied = np.array(tau)

    def applied_torques_n_m(self) -> np.ndarray:
        """The joint torques (7,) [N m] the last step applied (PyBullet's applied motor torques;
        NaN before the first step and in the kinematic mode)."""
        copied: np.ndarray = self._tau_applied.copy()
        return copied

    def gravity_torques_n_m(self) -> np.ndarray:
        """g(q) (7,) [N m] at the current q, from PyBullet's inverse dynamics with zero velocity
        and acceleration (NaN in the kinematic mode, which has no gravity). Gravity depends on
        the masses and centres of mass only, which both inertia options share."""
        if self.mode != "dynamic":
            return np.full(self.num_joints, np.nan)
        gravity: np.ndarray = np.array(pb.calculateInverseDynamics(
            self.robot_id, self._q.tolist(), self._zeros, self._zeros, physicsClientId=self._cid), dtype=float)
        return gravity

    def joint_positions_rad(self) -> np.ndarray:
        copied: np.ndarray = self._q.copy()
        return copied

    def joint_velocities_rad_s(self) -> np.ndarray:
        copied: np.ndarray = self._qd.copy()
        return copied

    def _ee_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """EE position (3,) [m] and linear Jacobian (3, 7) at the current q, cached until the
        next reset or step (the angular Jacobian's rows are kept for `_ee_axes`)."""
        if self._ee_cache is None:
            state = pb.getLinkState(self.robot_id, self._ee_link, computeForwardKinematics=True,
                                    physicsClientId=self._cid)
            linear, self._ee_angular_rows = pb.calculateJacobian(
                self.robot_id, self._ee_link, self._ee_point_in_link, self._q.tolist(), self._zeros,
                self._zeros, physicsClientId=self._cid)
            self._ee_cache = (np.array(state[4], dtype=float), _rows_to_array(linear))
            self._ee_orientation = state[5]
            self._ee_axes_cache = None
        return self._ee_cache

    def _ee_axes(self) -> np.ndarray:
        """The EE's angular Jacobian (3, 7) at the current q, its columns the joint axes; made from
        the rows `_ee_kinematics` kept only when asked (the DLS step never is)."""
        self._ee_kinematics()
        if self._ee_axes_cache is None:
            self._ee_axes_cache = _rows_to_array(self._ee_angular_rows)
        return self._ee_axes_cache

    def ee_position_world(self) -> np.ndarray:
        copied: np.ndarray = self._ee_kinematics()[0].copy()
        return copied

    def ee_orientation_world(self) -> np.ndarray:
        """The EE link frame's orientation, a unit quaternion [x, y, z, w] in the world frame."""
        self._ee_kinematics()
        return np.array(self._ee_orientation, dtype=float)

    def ee_jacobian_world(self) -> np.ndarray:
        copied: np.ndarray = self._ee_kinematics()[1].copy()
        return copied

    def ee_angular_jacobian_world(self) -> np.ndarray:
        """Angular Jacobian (3, 7) of the EE link at the current q: its columns are the joint
        axes in the world frame [rad/s per rad/s]."""
        copied: np.ndarray = self._ee_axes().copy()
        return copied

    def point_jacobian_world(self, link_index: int, point_in_link: Sequence[float]) -> np.ndarray:
        """Linear Jacobian (3, 7) at the current q of a point fixed to a link, given in the link's
        URDF frame [m]."""
        linear, _ = pb.calculateJacobian(self.robot_id, link_index, list(point_in_link),
                                         self._q.tolist(), self._zeros, self._zeros,
                                         physicsClientId=self._cid)
        return np.array(linear)

    def point_jacobian_at_world(self, link_index: int, point_world: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3, 7) at the current q of the point of link `link_index` that is now
        at `point_world` [m] (e.g. a closest point from `arm_proximities`)."""
        jac: np.ndarray = self.point_jacobians_at_world(np.array([link_index]), np.asarray(point_world)[None])[0]
        return jac

    def point_jacobians_at_world(self, link_indices: np.ndarray, points_world: np.ndarray) -> np.ndarray:
        """Linear Jacobians (m, 3, 7) of m points (m, 3) [m], each fixed to its link (m,).

        From the EE's Jacobians alone: joint j moves a point p at a_j x (p - o_j), and
        a_j x (p - o_j) = J_ee[:, j] + a_j x (p - x_ee), with a_j the angular Jacobian's
        column j; joints beyond the point's link do not move it."""
        (x_ee, jac_ee), axes = self._ee_kinematics(), self._ee_axes()       # (3,), (3, 7), (3, 7)
        r = (points_world - x_ee)[:, :, None]                                # (m, 3, 1)
        a = axes[None]                                                       # (1, 3, 7)
        jac = jac_ee[None] + np.stack([a[:, 1] * r[:, 2] - a[:, 2] * r[:, 1],
                                       a[:, 2] * r[:, 0] - a[:, 0] * r[:, 2],
                                       a[:, 0] * r[:, 1] - a[:, 1] * r[:, 0]], axis=1)
        counts = self._link_joint_count[np.asarray(link_indices)]           # (m,) joints moving each link
        moves = np.arange(self.num_joints)[None, :] < counts[:, None]        # (m, n)
        out: np.ndarray = jac * moves[:, None, :]
        return out

    def forward_position_world(self, q_rad: np.ndarray) -> np.ndarray:
        """End-effector position [m] at configuration q, leaving the arm there."""
        self.reset(q_rad)
        return self.ee_position_world()

    def arm_proximities(self, within_m: float = 0.0) -> list[LinkProximity]:
        """Every link's closest pair with every obstacle that is nearer than `within_m` [m],
        and at least each obstacle's closest pair (see `arm_proximity_arrays`)."""
        links, obstacles, distance, on_link, on_obstacle = self.arm_proximity_arrays(within_m)
        return [LinkProximity(link_index=int(links[i]), obstacle_index=int(obstacles[i]),
                              distance_m=float(distance[i]), point_on_link_world=on_link[i].copy(),
                              point_on_obstacle_world=on_obstacle[i].copy()) for i in range(links.size)]

    def capsule_proximity_arrays(self, within_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                  np.ndarray, np.ndarray]:
        """As `arm_proximity_arrays`, from the conservative capsule model of the links
        (robots.link_capsules: never farther than the mesh distance), every pair nearer than
        `within_m` [m]; far cheaper than the mesh query. The base is not modelled."""
        return pair_table_arrays(self.capsule_proximity_rows(within_m))

    def capsule_proximity_rows(self, within_m: float) -> list[tuple[float, ...]]:
        """`capsule_proximity_arrays` as rows of floats (link, obstacle, surface distance [m],
        point on the capsule (3), point on the obstacle (3) [m]): the controller's fast path."""
        model = self._capsule_model()
        self.capsule_backend_used = self._capsule_backend
        return model.proximity_rows(self._q, within_m)

    def _capsule_model(self) -> CapsuleArm | PinocchioCapsuleArm:
        """The capsule model with this simulation's obstacles, built on first use."""
        if self._capsules is None:
            if self.capsule_backend not in CAPSULE_BACKENDS:
                raise InputError("qp.capsule_backend", f"unknown {self.capsule_backend!r}; use one of "
                                                       f"{list(CAPSULE_BACKENDS)}")
            available = pinocchio_available()
            if self.capsule_backend == "pinocchio" and not available:
                raise InputError("qp.capsule_backend", "pinocchio needs the dynamics extra (pin >= 3.4): "
                                                       "pip install 'armbug[dynamics]', or use auto or pybullet")
            use_pinocchio = self.capsule_backend == "pinocchio" or (self.capsule_backend == "auto" and available)
            self._capsule_backend = "pinocchio" if use_pinocchio else "pybullet"
            capsules = link_capsules(self._cid, self.robot_id, self.spec)
            self._capsules = (PinocchioCapsuleArm(self.obstacles, self.contact_distances_m, capsules, self.spec,
                                                  fixed_link_capsules(self.spec)) if use_pinocchio
                              else CapsuleArm(self.obstacles, self.contact_distances_m, capsules, self.spec))
        return self._capsules

    def link_capsules_world(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The moving links' capsules (robots.link_capsules, the conservative model) at the current q
        in the world frame: link indices (k,), ends a (k, 3) and b (k, 3) [m], radii (k,) [m]."""
        if self._world_capsules is None:
            fitted = link_capsules(self._cid, self.robot_id, self.spec)
            found = [(link, a, b, r) for link, caps in enumerate(fitted) for a, b, r in caps]
            self._world_capsules = (np.array([f[0] for f in found], dtype=np.intp),
                                    np.array([f[1] for f in found], dtype=float).reshape(-1, 3),
                                    np.array([f[2] for f in found], dtype=float).reshape(-1, 3),
                                    np.array([f[3] for f in found], dtype=float))
        links, a_link, b_link, radii = self._world_capsules
        if links.size == 0:
            return links, a_link, b_link, radii
        states = pb.getLinkStates(self.robot_id, sorted(set(links.tolist())), computeForwardKinematics=True,
                                  physicsClientId=self._cid)
        frames = {link: state for link, state in zip(sorted(set(links.tolist())), states)}
        a_world, b_world = np.empty_like(a_link), np.empty_like(b_link)
        for i, link in enumerate(links.tolist()):
            position, orientation = frames[link][4], frames[link][5]
            rotation = np.array(pb.getMatrixFromQuaternion(orientation)).reshape(3, 3)
            a_world[i] = position + rotation @ a_link[i]
            b_world[i] = position + rotation @ b_link[i]
        return links, a_world, b_world, radii

    def capsule_self_rows(self, within_m: float) -> list[tuple[float, ...]]:
        """The capsule model's link pairs (`RobotSpec.self_row_pairs`) nearer than `within_m` [m] at
        the current q: rows (link a, link b, distance [m], point on a (3), point on b (3) [m]);
        conservative (never farther apart than the meshes)."""
        return self._capsule_model().self_rows(self._q, within_m)

    def self_rows_for_qp(self, within_m: float) -> list[tuple[float, ...]]:
        """The QP's self-clearance rows at the current q: every pair of `RobotSpec.self_row_pairs`
        nearer than `within_m` [m] on PyBullet's meshes, rows (link a, link b, distance [m], point on
        a (3), point on b (3) [m], unit normal from b to a (3)). A pair both of whose links have a
        capsule is asked on the meshes only when its capsules come within `within_m` (they are
        never farther apart than the meshes, so none is missed); a pair with the root (no capsule)
        is asked directly (PyBullet culls a far pair in a few us). The capsules alone would hold
        the arm where the meshes never come near (the xArm6's links 3 and 5: capsules 1 cm,
        meshes > 3 cm), and miss pairs whose capsules overlap by construction (the iiwa's wrist)."""
        if self._self_screened is None:
            self._self_screened = frozenset(
                (int(r[0]), int(r[1])) for r in self._capsule_model().self_rows(self.spec.home_q_rad, math.inf))
        near = {(int(r[0]), int(r[1])) for r in self._capsule_model().self_rows(self._q, within_m)}
        cid, robot = self._cid, self.robot_id
        rows: list[tuple[float, ...]] = []
        for a, b in self.spec.self_row_pairs:
            if (a, b) in self._self_screened and (a, b) not in near:
                continue
            found = pb.getClosestPoints(robot, robot, within_m, a, b, physicsClientId=cid)
            if found:
                c = min(found, key=lambda point: point[8])
                rows.append((a, b, c[8], *c[5], *c[6], *c[7]))
        return rows

    def arm_proximity_arrays(self, within_m: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                    np.ndarray, np.ndarray]:
        """`arm_proximities` as arrays: link indices (m,) int, obstacle indices (m,) int, surface
        distances (m,) [m], points on the links (m, 3) and on the obstacles (m, 3) [m].

        PyBullet culls pairs beyond its query radius cheaply, so each obstacle is queried only
        as far as needed: its closest distance last time plus PROXIMITY_MOTION_MARGIN_M, or
        `within_m` if larger. Whatever moved, the answer is exact: if the closest pair is now
        nearer it is inside the radius, and a query that finds nothing is repeated over the
        whole workspace."""
        return pair_table_arrays(self.arm_proximity_rows(within_m), self.contact_distances_m)

    def arm_proximity_rows(self, within_m: float = 0.0) -> list[tuple[float, ...]]:
        """`arm_proximity_arrays` before it becomes arrays: one row per pair, (link index,
        obstacle index, PyBullet's distance [m] (without the obstacle's contact offset), point on
        the link (3) [m], point on the obstacle (3) [m])."""
        rows: list[tuple[float, ...]] = []
        for k, found in enumerate(self._closest_points(within_m)):
            rows.extend([(c[3], k, c[8], *c[5], *c[6]) for c in found])
        if self._base_links:
            rows = [(-1, *r[1:]) if r[0] in self._base_links else r for r in rows]
        return rows

    def arm_clearance_pairs(self) -> list[tuple[int, int, float]]:
        """The pairs `arm_proximity_rows(0.0)` finds as (link index, obstacle index, surface
        distance [m], the obstacle's contact offset included), for a caller that needs only
        the distances (the trial's record: at least each obstacle's nearest link)."""
        pairs: list[tuple[int, int, float]] = []
        for k, (found, offset) in enumerate(zip(self._closest_points(0.0), self.contact_distances_m)):
            pairs.extend([(c[3], k, c[8] + offset) for c in found])
        if self._base_links:
            pairs = [(-1, k, d) if link in self._base_links else (link, k, d) for link, k, d in pairs]
        return pairs

    def _closest_points(self, within_m: float) -> list[tuple[tuple[Any, ...], ...]]:
        """PyBullet's closest points between the arm and each obstacle (one entry per obstacle,
        in order): every link within the query radius, at least the nearest (see
        `arm_proximity_arrays`); the radii are updated for the next step."""
        found_each = []
        cid, robot = self._cid, self.robot_id
        for k, body in enumerate(self.obstacle_ids):
            radius = max(self._query_radius_m[k], within_m - self.contact_distances_m[k])
            found = pb.getClosestPoints(robot, body, radius, physicsClientId=cid)
            if not found and radius < CLOSEST_POINTS_QUERY_M:
                found = pb.getClosestPoints(robot, body, CLOSEST_POINTS_QUERY_M, physicsClientId=cid)
            if not found:                                 # beyond the workspace: query as far as it is
                found = pb.getClosestPoints(robot, body, self._beyond_radius_m(k), physicsClientId=cid)
            self._query_radius_m[k] = min([CLOSEST_POINTS_QUERY_M, *[c[8] for c in found]]) \
                + PROXIMITY_MOTION_MARGIN_M
            found_each.append(found)
        return found_each

    def pair_closest_points(self, a: int, b: int, within_m: float) -> tuple[tuple[Any, ...], ...]:
        """PyBullet's closest points between links a and b of the arm nearer than `within_m` [m]."""
        return tuple(pb.getClosestPoints(self.robot_id, self.robot_id, within_m, a, b, physicsClientId=self._cid))

    def self_proximity_rows(self, within_m: float) -> list[tuple[float, ...]]:
        """The spec's non-adjacent link pairs (`RobotSpec.self_link_pairs`) nearer than `within_m`
        [m] on PyBullet's meshes at the current q: rows (link a, link b, distance [m], point on a (3),
        point on b (3) [m], unit normal from b to a (3)), the closest points of each pair."""
        rows: list[tuple[float, ...]] = []
        cid, robot = self._cid, self.robot_id
        for a, b in self.spec.self_link_pairs:
            found = pb.getClosestPoints(robot, robot, within_m, a, b, physicsClientId=cid)
            if found:
                c = min(found, key=lambda point: point[8])
                rows.append((a, b, c[8], *c[5], *c[6], *c[7]))
        return rows

    def self_clearance_m(self, within_m: float = SELF_QUERY_M) -> float:
        """The smallest distance [m] between non-adjacent links at the current q (`within_m` when
        every pair is farther)."""
        rows = self.self_proximity_rows(within_m)
        return min([within_m, *[r[2] for r in rows]])

    def _beyond_radius_m(self, k: int) -> float:
        """A query radius [m] that reaches obstacle k wherever it is: its centre's distance from
        the base plus its own size plus the arm's reach."""
        obstacle = self.obstacles[k]
        return float(np.linalg.norm(obstacle.center_world)) + obstacle.bounding_radius_m + ARM_REACH_M

    # -- stepping -------------------------------------------------------------------------
    def step(self, command: np.ndarray) -> None:
        qd_cmd = np.asarray(command, dtype=float)
        cid = self._cid
        self._advance_obstacles()
        if self.mode == "dynamic":
            pb.setJointMotorControlArray(self.robot_id, self._joint_indices, pb.VELOCITY_CONTROL,
                                         targetVelocities=qd_cmd.tolist(), forces=self._forces,
                                         physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            self._read_joint_state()
        else:
            self.reset(self._q + qd_cmd * self.timestep_s, qd_cmd)
        self.time_s += self.timestep_s

    def _advance_obstacles(self) -> None:
        """Move the moving obstacles' bodies by one timestep."""
        for body, obstacle in self._moving:
            if obstacle.advance(self.timestep_s):
                pb.resetBasePositionAndOrientation(body, obstacle.center_world.tolist(),
                                                   obstacle.orientation_xyzw.tolist(),
                                                   physicsClientId=self._cid)

    def close(self) -> None:
        if self._capsules is not None:
            self._capsules.close()
            self._capsules = None
        if self._cid >= 0:
            for body in self.obstacle_ids:
                pb.removeBody(body, physicsClientId=self._cid)
            self.obstacle_ids, self._moving = [], []
            if self.gui or not IDLE_WORLDS.give(self._world_key, self._cid, self.robot_id):
                pb.disconnect(physicsClientId=self._cid)
            self._cid = -1

    def __del__(self) -> None:  # pragma: no cover - best effort on garbage collection
        try:
            self.close()
        except Exception:
            pass
