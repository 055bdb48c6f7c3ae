"""The Clearpath Husky in its own PyBullet client (`--sim dynamic`): skid-steer on a ground plane,
four wheel velocity motors, gravity. Obstacles are 1 m tall bodies that are sensed, not felt: the
body's clearance comes from PyBullet's closest points, and a touch is a collision.

The base tracks its (forward speed, yaw rate) command with a PI loop on its measured twist (the
base velocity PyBullet reports: what a real base reads from wheel odometry and its gyro), added
to the wheel speeds the command maps to. Open loop the skid-steer does not do what it is told once
it turns while driving: a yaw-rate step takes 0.45 s to reach 63 % (0.09 s with the loop,
benchmarks/husky_response.py), and on the unseen wall map 3, commanded 0.48 m/s and 0.90-1.19
rad/s, it went 0.74 m/s and turned at 0.44 rad/s, so its controlled point ran ~0.25 m/s faster
towards the wall than the planner's barrier allowed and dipped 2.6 cm inside d_min (0.8 cm
outside it with the loop)."""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import pybullet_data  # type: ignore[import-untyped, unused-ignore]
from numpy.typing import NDArray

from ..core import husky
from ..core.obstacles import Obstacle
from ..core.planar import wheel_speeds_rad_s
from ._pybullet import pb
from .bodies import create_obstacle_body
from .wheeled import WheeledSimulation

GRAVITY_M_S2 = 9.81
SETTLE_TIME_S = 0.5
"""The Husky is dropped from rest and settles on its wheels this long [s] before the trial starts."""
BODY_QUERY_M = 20.0
"""Search radius of getClosestPoints [m]: beyond any 2-D scenario, so every obstacle answers."""
TWIST_GAIN = 1.0
"""Proportional gain of the twist loop: the wheels are driven for command + this x (command -
measured twist) [1]. 1: a twist error is corrected at the rate it arises (the wheel motors'
own velocity loop is stiff: 50 N m each)."""
TWIST_INTEGRAL_RATE_1_S = 10.0
"""Integral gain of the twist loop [1/s]: a steady error (the skid's slip while turning) is
removed with a time constant of ~1 / this = 0.1 s, the planner's barrier time constant
(boundary following's barrier_rate, 10/s), so the point follows the barrier's command."""
TWIST_INTEGRAL_LIMIT = 1.0
"""The integral term is held within this many times the Husky's speed and yaw-rate limits
(anti-windup: a command the skid-steer cannot meet, e.g. at the turn-rate limit, does not wind
the integral up) [1]."""
BODY_REACH_SLACK_M = 0.05
"""Added to the collision shapes' measured horizontal reach from the base [m]: the base's pitch
and roll while driving, the wheels' turning (the reach only screens which obstacles to query)."""


@contextmanager
def quiet_native_output() -> Iterator[None]:
    """File descriptors 1 and 2 pointed at /dev/null meanwhile: the URDF importer's warnings about
    the Husky's inertia-less links would break "one line on stderr"."""
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


class HuskySimulation(WheeledSimulation):
    """The Husky of pybullet_data driven by wheel velocity motors from (v [m/s], w [rad/s])."""

    mode = "dynamic"
    twist_feedback = True
    """The PI loop on the measured twist (module docstring); False: the open-loop drive."""

    def __init__(self, obstacles: Sequence[Obstacle], start_world: NDArray[np.float64],
                 target_world: NDArray[np.float64], gui: bool = False) -> None:
        super().__init__(obstacles, start_world, target_world)
        self.gui = gui
        self._cid = cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        if cid < 0:
            raise RuntimeError("could not connect to PyBullet")
        try:
            self._build_world(cid)
        except BaseException:
            pb.disconnect(physicsClientId=cid)   # a failed build leaks no client
            raise

    def _build_world(self, cid: int) -> None:
        """Ground, the Husky at the start pose (settled), the obstacles (not colliding with it)."""
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        pb.setTimeStep(self.timestep_s, physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=cid)
        self.ground_id = pb.loadURDF("plane.urdf", physicsClientId=cid)
        x0, y0, yaw0 = self._initial_pose.tolist()
        with quiet_native_output():
            self.robot_id = pb.loadURDF(husky.URDF_PATH, [x0, y0, 0.0],
                                        pb.getQuaternionFromEuler([0.0, 0.0, yaw0]), physicsClientId=cid)
        self.obstacle_ids = [create_obstacle_body(pb, cid, o, visual=True) for o in self.obstacles]
        for body in self.obstacle_ids:
            for link in range(-1, pb.getNumJoints(self.robot_id, physicsClientId=cid)):
                pb.setCollisionFilterPair(self.robot_id, body, link, -1, 0, physicsClientId=cid)
        self._twist_integral = np.zeros(2)   # time integral of (command - measured twist) [m, rad]
        self._drive(np.zeros(2))
        for _ in range(int(round(SETTLE_TIME_S / self.timestep_s))):
            pb.stepSimulation(physicsClientId=cid)
        self._pose = self._read_pose()
        self.body_reach_m = self._horizontal_reach_m() + BODY_REACH_SLACK_M

    def _horizontal_reach_m(self) -> float:
        """The farthest horizontal distance [m] of any collision shape's bounding-box corner from the
        base position (after settling)."""
        cid, base = self._cid, self._pose[:2]
        reach = 0.0
        for link in range(-1, pb.getNumJoints(self.robot_id, physicsClientId=cid)):
            low, high = pb.getAABB(self.robot_id, link, physicsClientId=cid)
            for cx in (low[0], high[0]):
                for cy in (low[1], high[1]):
                    reach = max(reach, math.hypot(cx - base[0], cy - base[1]))
        return reach

    def _read_pose(self) -> NDArray[np.float64]:
        position, quat = pb.getBasePositionAndOrientation(self.robot_id, physicsClientId=self._cid)
        x, y, z, w = quat
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return np.array([position[0], position[1], yaw])

    def base_pose(self) -> NDArray[np.float64]:
        """Base x [m], y [m], yaw [rad] (the base_footprint frame, on the ground)."""
        return np.copy(self._pose)

    def _drive(self, u: NDArray[np.float64]) -> None:
        left, right = wheel_speeds_rad_s(u, husky.WHEEL_TRACK_M * husky.PYBULLET_TRACK_MULTIPLIER,
                                         husky.EFFECTIVE_WHEEL_RADIUS_M)
        speeds = [left if j in husky.LEFT_WHEELS else right for j in husky.WHEEL_JOINTS]
        pb.setJointMotorControlArray(self.robot_id, list(husky.WHEEL_JOINTS), pb.VELOCITY_CONTROL,
                                     targetVelocities=speeds, forces=[husky.WHEEL_MOTOR_FORCE_N_M] * 4,
                                     physicsClientId=self._cid)

    def measured_twist(self) -> NDArray[np.float64]:
        """The base's forward speed [m/s] (along its heading) and yaw rate [rad/s], from PyBullet."""
        linear, angular = pb.getBaseVelocity(self.robot_id, physicsClientId=self._cid)
        yaw = float(self._pose[2])
        return np.array([math.cos(yaw) * linear[0] + math.sin(yaw) * linear[1], angular[2]])

    def _tracking_command(self, command: NDArray[np.float64]) -> NDArray[np.float64]:
        """What the wheels are driven for: the command plus the twist loop's PI correction."""
        if not self.twist_feedback:
            return command
        error = command - self.measured_twist()
        limit = TWIST_INTEGRAL_LIMIT * np.array([husky.MAX_SPEED_M_S, husky.MAX_YAW_RATE_RAD_S])
        self._twist_integral = np.clip(self._twist_integral + error * self.timestep_s,
                                       -limit / TWIST_INTEGRAL_RATE_1_S, limit / TWIST_INTEGRAL_RATE_1_S)
        return command + TWIST_GAIN * error + TWIST_INTEGRAL_RATE_1_S * self._twist_integral

    def step(self, command: NDArray[np.float64]) -> None:
        """Drive the wheels to track (v [m/s], w [rad/s]) (the twist loop) and advance one timestep."""
        self._drive(self._tracking_command(np.asarray(command, dtype=float)))
        pb.stepSimulation(physicsClientId=self._cid)
        self._pose = self._read_pose()
        self.time_s += self.timestep_s

    def body_clearance_m(self) -> float:
        """Smallest distance [m] between any of the Husky's collision shapes and any obstacle body.
        Obstacles are asked nearest first by a lower bound -- the base position's horizontal
        surface distance less `body_reach_m` (a 3-D distance is never below its horizontal part)
        -- and only while that bound is below the best distance found: the same minimum as asking
        all of them, for ~1-2 PyBullet queries a step instead of one per obstacle."""
        base = self._pose[:2].tolist()
        bounds = sorted((o.distance_and_normal_floats(base)[0] - self.body_reach_m, body)
                        for o, body in zip(self.obstacles, self.obstacle_ids))
        best = math.inf
        for bound, body in bounds:
            if bound >= best:
                break
            for point in pb.getClosestPoints(self.robot_id, body, min(BODY_QUERY_M, max(best, 0.0)),
                                             physicsClientId=self._cid):
                best = min(best, float(point[8]))
        return best

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self._cid >= 0:
            pb.disconnect(physicsClientId=self._cid)
            self._cid = -1
