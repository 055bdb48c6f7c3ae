"""`Avoider`: armbug's reactive stack (a planner and a whole-arm velocity controller) as a
library, called once per control period from the user's own loop. No simulator is behind
it: kinematics, Jacobians and link distances come from Pinocchio + coal (`arm_model`).

    av = Avoider(planner="boundary-following", controller="qp")
    av.reset(target_world, obstacles, q)
    while True:
        out = av.step(q)             # out.qd [rad/s], out.status None until it stops
        if out.status: break
        q = q + out.qd * av.dt       # or send out.qd to the robot / another simulator

The plan step and the stopping rules are the trial's own code (`rules`): "reached" within
GOAL_TOLERANCE_M of the target;
"deadlock" when the EE moved slower than DEADLOCK_SPEED_M_S for more than DEADLOCK_TIME_S;
"stalled" when the planner gives up (the trial's status "loop": boundary-following came
back round to its hit point); "stopped_safe" (the trial's too) once the QP has held the arm
still because a moving obstacle closes in faster than the arm can leave. Collisions and time
limits are the caller's to judge: the Avoider sees capsules, not the robot's meshes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control import Controller, make_controller
from ..control.base import PairRow
from ..control.swept import corridor_rows, has_moving_ball
from ..core.config import GOAL_TOLERANCE_M, SUPERVISED_PLANNERS
from ..core.errors import InputError
from ..core.obstacles import Obstacle
from ..core.robot_spec import RobotSpec
from ..planners import MODE_NAMES, make_planner, planner_class
from .arm_model import PinocchioArm
from .command import arm_command
from .robot_model import robot_model
from .rules import StopRules, plan_step

FloatArray = npt.NDArray[np.float64]

CONTROL_PERIOD_S = 1.0 / 240.0
"""The default control period [s]: the trial's (PyBullet's) timestep."""
JOINT_LIMIT_TOLERANCE_RAD = 1e-6
"""A q given to `reset` or `step` may lie outside the arm's joint limits by this much [rad]
(round-off, a sensor's last bit: the position dampers bring such a joint back inside); farther
out is bad input (InputError naming the joint)."""
PLANNER_GAVE_UP_STATUS = "stalled"
"""The Avoider's status when the planner gives up (the trial records the planner's reason)."""


@dataclass(slots=True)
class AvoiderOutput:
    """One control step's answer, world frame."""

    qd: FloatArray
    """Joint velocity command (n,) [rad/s], within the speed and position limits (zero once stopped)."""
    mode: str
    """The planner's mode ("GO_TO_GOAL" or "FOLLOW_BOUNDARY")."""
    status: str | None
    """None while running, else "reached", "deadlock", "stalled" or "stopped_safe"."""
    ee_clearance: float
    """The EE point's smallest surface distance to an obstacle [m] (inf: no obstacle)."""
    arm_clearance: float
    """The links' (capsules') smallest surface distance to an obstacle [m] (inf: no obstacle)."""
    x: FloatArray
    """The EE position (3,) [m] at the q given."""
    v_des: FloatArray
    """The planner's desired EE velocity (3,) [m/s]."""
    safe_stop: bool = False
    """True when the controller found no admissible motion (qd = 0); `reason` says why."""
    reason: str = ""


def _finite_vector(value: Any, field: str, size: int, unit: str) -> FloatArray:
    """`value` as a finite float vector of `size`, or InputError naming `field`."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, f"must be {size} numbers [{unit}], got {value!r}") from None
    if arr.shape != (size,):
        raise InputError(field, f"must have shape ({size},) [{unit}], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, f"must be finite, got {arr.tolist()}")
    return arr


def _positive(value: Any, field: str, allow_zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with allow_zero), or InputError naming `field`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0.0 or (value == 0.0 and not allow_zero):
        raise InputError(field, f"must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return float(value)


def _obstacles(obstacles: Sequence[Obstacle], field: str = "obstacles") -> list[Obstacle]:
    """Copies of 3-D obstacles (armbug.Sphere, Box, Point), or InputError."""
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Iterable):
        raise InputError(field, f"must be a sequence of armbug.Sphere, Box or Point, got {obstacles!r}")
    out = []
    for k, obstacle in enumerate(obstacles):
        if not isinstance(obstacle, Obstacle) or obstacle.dim != 3:
            raise InputError(f"{field}[{k}]", f"must be a 3-D armbug.Sphere, Box or Point, got {obstacle!r}")
        out.append(obstacle.clone())
    return out


class Avoider:
    """The planner + controller of `armbug run` for one arm, stepped by the caller.

    `robot`, `planner`, `controller` and their parameters are the CLI's names; `d_min` [m] is
    the EE point's clearance, `arm_clearance` [m] the links' (the QP's d_s), `dt` [s] the
    control period, `seed` the planner's randomness (as `armbug run --seed`). Bad names or
    values raise armbug.InputError."""

    def __init__(self, robot: str | RobotSpec = "iiwa", planner: str = "boundary-following", controller: str = "qp",
                 d_min: float = 0.2, arm_clearance: float = 0.1, dt: float = CONTROL_PERIOD_S,
                 planner_params: dict[str, Any] | None = None, controller_params: dict[str, Any] | None = None,
                 seed: int = 0) -> None:
        self.robot = robot_model(robot)
        if planner in SUPERVISED_PLANNERS:
            raise InputError("planner", f"{planner} supervises a simulated trial (OMPL on PyBullet); the Avoider "
                                        "takes a reactive planner")
        planner_class(planner).make_params(dict(planner_params or {}))       # bad parameters: now
        self.planner_name = planner
        self.planner_params = dict(planner_params or {})
        self.d_min = _positive(d_min, "d_min")
        self.arm_clearance = _positive(arm_clearance, "arm_clearance", allow_zero=True)
        self.dt = _positive(dt, "dt")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError("seed", f"must be an integer >= 0, got {seed!r}")
        self.seed = int(seed)
        params = dict(controller_params or {})
        if controller == "qp":
            if params.get("link_model", "capsules") != "capsules":
                raise InputError("qp.link_model", "the Avoider has the capsule model only (no meshes); use capsules")
            if params.get("capsule_backend", "auto") == "pybullet":
                raise InputError("qp.capsule_backend", "the Avoider computes capsules with Pinocchio; use auto")
            params.setdefault("arm_clearance", self.arm_clearance)
        self._controller_params = params
        self.controller_name = controller
        self.controller = self._make_controller()
        self._controller_used = False
        self._self_radius_m = self.controller.self_radius_m()
        """The QP's self-clearance rows want the link pairs nearer than this [m] (0: no rows)."""
        self.arm = PinocchioArm(self.robot, self_rows=self._self_radius_m > 0.0)
        self.num_joints = self.arm.num_joints
        self._q_shape = (self.num_joints,)
        self._radius_m = self.controller.proximity_radius_m()
        self._needs_proximity = self.controller.needs_proximity
        self._zeros = np.zeros(self.num_joints)
        spec = self.robot.spec
        self._q_low = (spec.joint_lower_rad - JOINT_LIMIT_TOLERANCE_RAD).tolist()      # [rad]
        self._q_high = (spec.joint_upper_rad + JOINT_LIMIT_TOLERANCE_RAD).tolist()
        self._static_obstacles = True
        """No obstacle has a velocity: the controller is given none (they would all be zero)."""
        self._moving_balls = False
        """Some obstacle is a moving sphere (control.swept's corridors: none otherwise)."""
        self._target: list[float] = []
        self._planner: Any = None
        self.obstacles: list[Obstacle] = []
        self.status: str | None = None
        self.steps = 0
        """Calls of `step` since the last reset."""
        self._rules = StopRules((), self.dt, gave_up_status=PLANNER_GAVE_UP_STATUS)
        self._last_outrun = False
        self._outrun = False
        """The QP held the arm still for an outrun (a moving obstacle faster than the arm can
        leave): the next step's status is "stopped_safe", as the trial's."""
        self._mode = MODE_NAMES[0]

    def _make_controller(self) -> Controller:
        """A fresh controller (the trial's is one per run: the self rows' first-step floors are
        per reach)."""
        controller = make_controller(self.controller_name, self._controller_params, self.robot.spec)
        controller.counters.record_solve_times = False      # no list growing by a float per step
        return controller

    # -- episode ------------------------------------------------------------------------------
    def reset(self, target: Any, obstacles: Sequence[Obstacle], q: Any, seed: int | None = None) -> None:
        """Start a new reach: the EE target [m] (3,) in the world frame, the obstacles (armbug.Sphere,
        Box, Point; copied), the arm's joints q [rad] (n,); `seed` (default the constructor's)
        re-seeds the planner, so that the same reset gives the same run."""
        target_world = _finite_vector(target, "target", 3, "m")
        self._check_q(q)
        self._set_obstacles(obstacles)
        self._planner = make_planner(self.planner_name, target_world, self.d_min, self.planner_params,
                                     robot_base_world=np.zeros(3))
        planner_rng = np.random.default_rng(np.random.SeedSequence(self.seed if seed is None else seed).spawn(3)[0])
        self._planner.reset(planner_rng)
        self._target = target_world.tolist()
        self.status, self.steps = None, 0
        self._rules = StopRules(self._target, self.dt, gave_up_status=PLANNER_GAVE_UP_STATUS)
        self._outrun = False
        self._mode = MODE_NAMES[0]
        if self._controller_used:
            self.controller = self._make_controller()
            self._controller_used = False

    def _check_q(self, q: Any) -> FloatArray:
        """q [rad] as a float array (n,), or InputError: wrong length, not finite, or a joint
        outside its limits by more than JOINT_LIMIT_TOLERANCE_RAD (the field names the joint)."""
        q_rad = _finite_vector(q, "q", self.num_joints, "rad")
        names = self.robot.spec.joint_names or tuple(f"joint {j}" for j in range(self.num_joints))
        for j, (v, low, high) in enumerate(zip(q_rad.tolist(), self._q_low, self._q_high)):
            if not low <= v <= high:
                lower, upper = float(self.robot.spec.joint_lower_rad[j]), float(self.robot.spec.joint_upper_rad[j])
                raise InputError(f"q[{j}]", f"{names[j]} at {v!r} rad is outside its limits [{lower!r}, {upper!r}] "
                                            f"rad (tolerance {JOINT_LIMIT_TOLERANCE_RAD} rad)")
        return q_rad

    def _fast_q(self, q: Any) -> tuple[FloatArray, list[float]]:
        """`_check_q` without its copy for a float64 array (n,) that is within the limits (the
        comparisons are False for nan, so a non-finite q takes the checked path); and q's floats."""
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == self._q_shape:
            floats = q.tolist()
            for v, low, high in zip(floats, self._q_low, self._q_high):
                if not low <= v <= high:
                    break
            else:
                return q, floats
        q_rad = self._check_q(q)
        return q_rad, q_rad.tolist()

    def _set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Copies of the obstacles from now on (InputError when one is not a 3-D shape)."""
        self.obstacles = _obstacles(obstacles)
        self.arm.set_obstacles(self.obstacles)
        self._static_obstacles = not any(o.velocity_world.any() for o in self.obstacles)
        self._moving_balls = has_moving_ball(self.obstacles)

    # -- one control period -----------------------------------------------------------------
    def step(self, q: Any, obstacles: Sequence[Obstacle] | None = None) -> AvoiderOutput:
        """The joint velocity command [rad/s] for the arm at q [rad] (n,), and what the stack
        sees. `obstacles`, when given, replace the previous ones (new poses, velocities [m/s]
        in `velocity_world`: the QP's clearance rows take the obstacles' approach into account)."""
        q_rad, x, x_floats, ee_clearances, ee_clearance = self._measure(q, obstacles)
        self.steps += 1
        status = self.status or self._rules.check(x_floats, self._planner, self._outrun)
        if status is not None:
            self.status = status
            return self._stopped(x, ee_clearance)
        plan = plan_step(self._planner, x, self.obstacles, ee_clearances)
        self._mode = MODE_NAMES[int(plan.mode)]
        out = self._control(q_rad, x, plan.v_des_world, ee_clearances, ee_clearance)
        self._outrun = self._outrun or self._last_outrun
        return out

    def track(self, q: Any, v_des: Any, obstacles: Sequence[Obstacle] | None = None) -> AvoiderOutput:
        """The controller alone, for a caller that is its own planner: the joint velocities
        [rad/s] that track the EE velocity v_des [m/s] (3,) at q [rad] within the joint limits
        (and, with the QP, the link and EE clearances). Its status is "reached" or None."""
        q_rad, x, x_floats, ee_clearances, ee_clearance = self._measure(q, obstacles)
        self.steps += 1
        v_world = _finite_vector(v_des, "v_des", 3, "m/s")
        if math.dist(x_floats, self._target) <= GOAL_TOLERANCE_M:
            return self._stopped(x, ee_clearance, "reached")
        return self._control(q_rad, x, v_world, ee_clearances, ee_clearance)

    def observe(self, q: Any, obstacles: Sequence[Obstacle] | None = None) -> tuple[FloatArray, float, float]:
        """What the stack sees at q [rad] (n,), without a command: the EE position x [m] (3,),
        the EE point's and the links' (capsules') smallest obstacle clearances [m]. `obstacles`,
        when given, replace the previous ones. A `step` or `track` at the same q and obstacles
        reuses this call's kinematics (a loop that observes after moving pays for them once)."""
        _, x, _, _, ee_clearance = self._measure(q, obstacles)
        return x, ee_clearance, self.arm.arm_clearance_m()

    def _measure(self, q: Any, obstacles: Sequence[Obstacle] | None) -> tuple[
            FloatArray, FloatArray, list[float], list[tuple[float, Any]], float]:
        """q checked, the obstacles replaced, the arm updated: q, x [m] (an array and its floats),
        each obstacle's EE distance [m] and normal, the smallest of those distances [m]."""
        if self._planner is None:
            raise InputError("reset", "call reset(target, obstacles, q) before step")
        q_rad, q_floats = self._fast_q(q)
        if obstacles is not None:
            self._set_obstacles(obstacles)
        self.arm.update(q_rad, q_floats)
        x = self.arm.ee_position_world()
        x_floats = x.tolist()
        ee_clearances = [o.distance_and_normal_floats(x_floats) for o in self.obstacles]
        return q_rad, x, x_floats, ee_clearances, min([d for d, _ in ee_clearances], default=math.inf)

    def _velocities(self) -> list[FloatArray]:
        """The obstacles' velocities [m/s] (3,) each, world frame (none when all are still: the
        clearance rows' obstacle terms are then 0 either way)."""
        return [] if self._static_obstacles else [o.velocity_world for o in self.obstacles]

    def _swept_rows(self) -> tuple[list[PairRow], list[FloatArray]] | None:
        """The capsules against the moving balls' corridors over the controller's swept horizon
        (control.swept: each ball's prescribed motion ahead of its own time, or its velocity held),
        as the PyBullet trial gives them."""
        if not self._moving_balls:                                # no corridor to sweep
            return None
        return corridor_rows(self.arm.link_capsules_world, self.obstacles, None, self.controller.swept_horizon_s(),
                             self._radius_m)

    def _stopped(self, x: FloatArray, ee_clearance: float, status: str | None = None) -> AvoiderOutput:
        return AvoiderOutput(self._zeros.copy(), self._mode, status or self.status, ee_clearance,
                             self.arm.arm_clearance_m(), x, np.zeros(3))

    def _control(self, q_rad: FloatArray, x: FloatArray, v_des: FloatArray, ee_clearances: list[tuple[float, Any]],
                 ee_clearance: float) -> AvoiderOutput:
        """The controller's command for v_des [m/s] at q [rad], x [m]."""
        arm = self.arm
        needs = self._needs_proximity
        self._controller_used = True
        control = arm_command(self.controller, q_rad, arm.ee_jacobian_world(), v_des, self.dt, self._velocities,
                              ee_clearances, self.d_min, arm.point_jacobians_at_world,
                              arm.ee_angular_jacobian_world() if needs else None, x,
                              arm.proximity_rows(self._radius_m) if needs else None,
                              self_rows=arm.self_rows(self._self_radius_m) if needs and self._self_radius_m > 0.0
                              else None,
                              ee_jacobian_6=arm.ee_jacobian_6_world(),
                              swept=self._swept_rows() if needs else None)
        self._last_outrun = control.outrun
        return AvoiderOutput(control.qd_rad_s, self._mode, None, ee_clearance, arm.arm_clearance_m(), x, v_des,
                             control.safe_stop, control.reason)

    # -- configurations and torques ---------------------------------------------------------
    def solve_ik(self, position: Any, clear: bool = True) -> FloatArray:
        """Joint positions [rad] (n,) putting the EE at `position` [m] (world) within 0.1 mm:
        `armbug run`'s own start configuration for these obstacles and this controller (clear:
        moved in its null space until the links keep the controller's start clearance, as the
        trial does for the QP). It computes the mesh distances with PyBullet (loaded here, not in
        `step`); UnreachableError when the arm cannot reach the position."""
        from ..robots.iiwa import ArmSimulation
        from ..robots.ik import raise_arm_clearance, solve_position_ik

        x_world = _finite_vector(position, "position", 3, "m")
        sim = ArmSimulation(self.obstacles, "kinematic", spec=self.robot.spec)
        try:
            q = solve_position_ik(sim, x_world, "position")
            start_clearance = self.controller.start_clearance_m()
            if clear and start_clearance is not None:
                q = raise_arm_clearance(sim, q, x_world, start_clearance)
        finally:
            sim.close()
        return np.asarray(q, dtype=float)

    def torque(self, q: Any, qd: Any, qdd_ref: Any) -> FloatArray:
        """Computed torque tau = M(q) qdd_ref + C(q, qd) qd + g(q) (n,) [N m] from Pinocchio on the
        URDF (q [rad], qd [rad/s], qdd_ref [rad/s^2], each (n,)); joint damping excluded."""
        n = self.num_joints
        return self.arm.inverse_dynamics(_finite_vector(q, "q", n, "rad"), _finite_vector(qd, "qd", n, "rad/s"),
                                         _finite_vector(qdd_ref, "qdd_ref", n, "rad/s^2"))


__all__ = ["Avoider", "AvoiderOutput"]
