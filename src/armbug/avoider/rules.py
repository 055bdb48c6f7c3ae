"""The reactive loop's plan step and stopping rules, one copy for every loop.

Both the `Avoider` (Pinocchio's measurements) and the PyBullet trial (the simulation's) call
`plan_step` once per control period and check `StopRules` once per period before it, so a
user's loop and `armbug run` sense, plan and stop by the same code; only the measurements
differ (PyBullet stays the trial's kinematics, physics and recorder).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from ..core.config import DEADLOCK_SPEED_M_S, DEADLOCK_TIME_S, GOAL_TOLERANCE_M
from ..core.floatvec import FloatVec
from ..core.obstacles import Obstacle
from ..core.sensing import NoisySensor
from ..planners import Planner, PlannerOutput


class HasStatus(Protocol):
    """A supervisor as the stopping rules see it: its status ends the run when not None."""

    @property
    def status(self) -> str | None: ...


def plan_step(planner: Planner, x_world: np.ndarray, obstacles: list[Obstacle],
              ee_clearances: Sequence[tuple[float, FloatVec]], sensor: NoisySensor | None = None,
              observe: Callable[[list[Obstacle]], None] | None = None) -> PlannerOutput:
    """The planner's output at the EE position x [m] (3,) among the obstacles (world frame).
    Without a sensor it plans on the true obstacles with their EE distances and normals
    `ee_clearances` (computed once by the caller); with one, on what the sensor reports at x,
    and the sensor then predicts with the planned velocity [m/s]. `observe`, when given (a
    supervisor), sees the obstacles the planner plans on."""
    if sensor is None:
        if observe is not None:
            observe(obstacles)
        return planner.plan(x_world, obstacles, ee_clearances)
    x_sensed, sensed = sensor.sense(x_world, obstacles)
    if observe is not None:
        observe(sensed)
    out = planner.plan(x_sensed, sensed)
    sensor.predict(out.v_des_world)
    return out


class StopRules:
    """One run's stopping rules, checked once per control period at the EE position x [m]
    (floats), in this order:

    - "reached": within GOAL_TOLERANCE_M [m] of the target (and, when asked, the orientation too);
    - "collision": the caller's touch test says a part of the robot touches;
    - the planner gave up: its reason (`Planner.gave_up`, e.g. "loop"), or `gave_up_status`;
    - "stopped_safe": the controller held the arm still for an outrun;
    - a supervisor's status (a supervised run has its own window rule instead of the deadlock);
    - "deadlock": the EE moved slower than DEADLOCK_SPEED_M_S [m/s] for longer than
      `deadlock_time_s` [s] (away from the goal).

    dt_s [s] is the control period; x of the previous check is kept for the speed."""

    def __init__(self, target_world: Sequence[float], dt_s: float, deadlock_time_s: float = DEADLOCK_TIME_S,
                 gave_up_status: str | None = None) -> None:
        self._target = [float(v) for v in target_world]
        self.dt_s = dt_s
        self.deadlock_time_s = deadlock_time_s
        self.gave_up_status = gave_up_status
        self.slow_time_s = 0.0
        """How long [s] the EE has been slower than the deadlock speed."""
        self._x_prev: list[float] | None = None

    def check(self, x: list[float], planner: Planner, outrun: bool = False, touching: bool = False,
              orientation_reached: Callable[[], bool] | None = None,
              supervisor: HasStatus | None = None) -> str | None:
        """The status that ends the run at x [m] (floats), or None to go on (x is then kept as
        the previous position). `orientation_reached` is asked only at the goal."""
        at_goal = math.dist(x, self._target) <= GOAL_TOLERANCE_M
        if at_goal and (orientation_reached is None or orientation_reached()):
            return "reached"
        if touching:
            return "collision"
        if planner.gave_up is not None:
            return self.gave_up_status or planner.gave_up
        if outrun:
            return "stopped_safe"
        if supervisor is not None:
            if supervisor.status is None:
                self._x_prev = x
            return supervisor.status
        if self._x_prev is not None:
            slow = math.dist(x, self._x_prev) < DEADLOCK_SPEED_M_S * self.dt_s and not at_goal   # at the goal: turning
            self.slow_time_s = self.slow_time_s + self.dt_s if slow else 0.0
            if self.slow_time_s > self.deadlock_time_s:
                return "deadlock"
        self._x_prev = x
        return None
