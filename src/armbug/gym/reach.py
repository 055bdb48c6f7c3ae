"""`armbug/Reach-v0`: reach a suite scenario's target with an arm (default the iiwa), its joints
integrated kinematically (q += qd dt, dt = 1/240 s), the commands through armbug's controller.

Options (gymnasium.make keywords): `robot` (a named arm: iiwa, panda, xarm6; the suites are drawn
in its workspace, its limits bound the spaces), `suite` (a 3-D suite: seed, clutter, ...), `seed` (the
scenario; None: each reset draws one from the reset's seed), `controller` (qp or dls),
`action` ("ee_velocity": the EE velocity (3,) [m/s], at most the planners' speed cap per
axis; "joint_velocity": joint velocities (n,) [rad/s], mapped to their EE velocity J a and
tracked through the controller, so that the QP's joint limits and clearance rows hold),
`max_time` [s]. In a moving suite (moving, workcell-moving) the obstacles move on by dt each step,
as in `armbug run`, and the controller sees their velocities.

Observation (a Dict, world frame, float64): `q` (n,) [rad], `qd` (n,) [rad/s] (the last
command), `ee_position` (3,) [m], `target` (3,) [m], `to_obstacle` (3,) [m]: the vector from
the EE point to the nearest obstacle surface point.

Reward, per step (all distances in m):

    r = PROGRESS_WEIGHT * (|x_prev - target| - |x - target|)
        - CLEARANCE_WEIGHT * max(0, d_min - ee_clearance)
        + REACHED_BONUS   if reached
        - COLLISION_PENALTY if collision

`terminated`: reached (|x - target| <= 5 mm) or collision (the EE point or a link's capsule
touches an obstacle: the capsules hold the meshes, so this is conservative). `truncated`:
`max_time` simulated seconds. `info`: status (None, "reached" or "collision"),
ee_clearance and arm_clearance [m], the scenario seed, safe_stop.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from ..avoider import Avoider
from ..core.config import GOAL_TOLERANCE_M, MAX_TIME_S
from ..core.errors import InputError
from ..core.obstacles import Obstacle
from ..core.robot_spec import NAMED_ARMS, named_robot
from ..core.scenario import make_scenario
from ..planners.base import MAX_SPEED_M_S

FloatArray = npt.NDArray[np.float64]

ACTIONS = ("ee_velocity", "joint_velocity")
PROGRESS_WEIGHT = 10.0
"""Reward per metre of approach to the target [1/m]."""
CLEARANCE_WEIGHT = 10.0
"""Penalty per metre the EE is inside d_min, per step [1/m]."""
REACHED_BONUS = 10.0
COLLISION_PENALTY = 10.0
WORKSPACE_BOUND_M = 10.0
"""The position observations' bound [m] (any scenario's target and obstacles lie well inside)."""
SCENARIO_SEED_RANGE = 2**31 - 1
"""A drawn scenario seed is below this."""


class ReachEnv(gymnasium.Env[dict[str, FloatArray], FloatArray]):
    """See the module docstring."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, suite: str = "seed", seed: int | None = None, controller: str = "qp",
                 action: str = "ee_velocity", max_time: float = MAX_TIME_S, render_mode: str | None = None,
                 robot: str = "iiwa") -> None:
        if robot not in NAMED_ARMS:
            raise InputError("robot", f"unknown arm {robot!r}; use one of {list(NAMED_ARMS)}")
        if action not in ACTIONS:
            raise InputError("action", f"unknown action space {action!r}; use one of {list(ACTIONS)}")
        if render_mode is not None:
            raise InputError("render_mode", "armbug/Reach-v0 does not render (use armbug run --gui)")
        if isinstance(max_time, bool) or not isinstance(max_time, (int, float)) or not math.isfinite(max_time) \
                or max_time <= 0.0:
            raise InputError("max_time", f"must be a finite number > 0 [s], got {max_time!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise InputError("seed", f"must be None or an integer >= 0, got {seed!r}")
        self.arm_spec = spec = named_robot(robot)
        probe = make_scenario(suite, 0, spec)
        if probe.dim != 3:
            raise InputError("suite", f"{suite} is a 2-D suite; Reach-v0 drives an arm (3-D suites)")
        self.suite, self.scenario_seed, self.action, self.max_time_s = suite, seed, action, float(max_time)
        self.avoider = Avoider(robot=robot, controller=controller, d_min=probe.d_min)
        self.dt = self.avoider.dt
        self.max_steps = int(math.ceil(self.max_time_s / self.dt))
        n = self.avoider.num_joints
        speed = spec.joint_speed_limit_rad_s
        unbounded = spaces.Box(-WORKSPACE_BOUND_M, WORKSPACE_BOUND_M, (3,), np.float64)
        self.observation_space = spaces.Dict({  # type: ignore[assignment]
            "q": spaces.Box(spec.joint_lower_rad, spec.joint_upper_rad, (n,), np.float64),
            "qd": spaces.Box(-speed, speed, (n,), np.float64),
            "ee_position": unbounded, "target": unbounded, "to_obstacle": unbounded})
        self.action_space = (spaces.Box(-MAX_SPEED_M_S, MAX_SPEED_M_S, (3,), np.float64) if action == "ee_velocity"
                             else spaces.Box(-speed, speed, (n,), np.float64))
        self._q = np.zeros(n)
        self._qd = np.zeros(n)
        self._x = np.zeros(3)
        self._target = np.zeros(3)
        self._steps = 0
        self._world: list[Obstacle] = []
        """The obstacles now (the env's copies; a moving suite's move on by dt every step)."""
        self._moving = False
        self._current_seed = 0
        self.d_min = probe.d_min

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[
            dict[str, FloatArray], dict[str, Any]]:
        """A new reach: the scenario `seed` option, else the env's, else one drawn from the reset's seed."""
        super().reset(seed=seed)
        chosen = (options or {}).get("seed", self.scenario_seed)
        self._current_seed = int(self.np_random.integers(SCENARIO_SEED_RANGE)) if chosen is None else int(chosen)
        scenario = make_scenario(self.suite, self._current_seed, self.arm_spec)
        av = self.avoider
        av.d_min = self.d_min = scenario.d_min
        av.reset(scenario.target, scenario.obstacles, self.arm_spec.home_q_rad.copy(), seed=self._current_seed)
        self._q = av.solve_ik(scenario.start)
        av.reset(scenario.target, scenario.obstacles, self._q, seed=self._current_seed)
        self._world = [o.clone() for o in scenario.obstacles]
        self._moving = any(o.moving for o in self._world)
        self._qd = np.zeros(av.num_joints)
        self._target = np.asarray(scenario.target, dtype=float)
        self._steps = 0
        self._x, ee_clearance, arm_clearance = av.observe(self._q)
        return self._observation(), self._info(None, ee_clearance, arm_clearance, False)

    def step(self, action: Any) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        """Command the arm for one period; the observation after it, the reward, terminated, truncated, info."""
        av = self.avoider
        a = np.clip(self._action(action), self.action_space.low, self.action_space.high)  # type: ignore[attr-defined]
        v_des = a if self.action == "ee_velocity" else av.arm.ee_jacobian_world() @ a
        out = av.track(self._q, v_des)              # the kinematics of the last observation, reused
        speed = self.arm_spec.joint_speed_limit_rad_s
        self._qd = np.clip(out.qd, -speed, speed)
        self._q = np.clip(self._q + self._qd * self.dt, self.arm_spec.joint_lower_rad, self.arm_spec.joint_upper_rad)
        self._steps += 1
        x_prev = self._x
        if self._moving:                            # the world one period on: the obstacles at t + dt
            for obstacle in self._world:
                obstacle.advance(self.dt)
        self._x, ee_clearance, arm_clearance = av.observe(self._q, self._world if self._moving else None)
        distance = float(np.linalg.norm(self._x - self._target))
        status = None
        if distance <= GOAL_TOLERANCE_M:
            status = "reached"
        elif ee_clearance <= 0.0 or arm_clearance <= 0.0:
            status = "collision"
        reward = (PROGRESS_WEIGHT * (float(np.linalg.norm(x_prev - self._target)) - distance)
                  - CLEARANCE_WEIGHT * max(0.0, self.d_min - ee_clearance)
                  + (REACHED_BONUS if status == "reached" else 0.0)
                  - (COLLISION_PENALTY if status == "collision" else 0.0))
        truncated = status is None and self._steps >= self.max_steps
        return (self._observation(), float(reward), status is not None, truncated,
                self._info(status, ee_clearance, arm_clearance, out.safe_stop))

    def _action(self, action: Any) -> FloatArray:
        """`action` as the action space's finite float vector, or InputError naming the field."""
        shape = self.action_space.shape
        try:
            a = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise InputError("action", f"must be {shape} numbers, got {action!r}") from None
        if a.shape != shape:
            raise InputError("action", f"must have shape {shape} ({self.action}), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError("action", f"must be finite, got {a.tolist()}")
        return a

    def _observation(self) -> dict[str, FloatArray]:
        obstacles = self._world
        to_obstacle = np.zeros(3)
        if obstacles:
            nearest = min(obstacles, key=lambda o: o.surface_distance_m(self._x))
            to_obstacle = nearest.closest_point_world(self._x) - self._x
        return {"q": self._q.copy(), "qd": self._qd.copy(), "ee_position": self._x.copy(),
                "target": self._target.copy(), "to_obstacle": to_obstacle}

    def _info(self, status: str | None, ee_clearance: float, arm_clearance: float, safe_stop: bool) -> dict[str, Any]:
        return {"status": status, "ee_clearance": float(ee_clearance), "arm_clearance": float(arm_clearance),
                "scenario_seed": self._current_seed, "safe_stop": bool(safe_stop)}
