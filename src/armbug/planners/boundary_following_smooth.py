"""boundary-following-smooth: the hybrid boundary-following planner with a smoothed command.

Measured first (benchmarks/effort_breakdown.py, seed suite, torque actuation, dls): boundary
following's effort sits in two one-step velocity jumps, not along the boundary. At the start
the command jumps from rest to the 0.3 m/s speed cap in one 1/240 s step; at the entry corner
(following starts L = 0.1 m from the boundary) the direction turns by asin(R / (R + L)) ~ 42 deg
in one step. Those two steps hold ~93 % of effort_dynamic and ~97 % of jerk_ee; the switch
back, the boundary itself and the arrival hold the rest.

So this variant keeps the automaton (modes, guards, planes, d_min, fat guard: the parent's)
and passes its velocity command v_raw through a critically damped second-order filter with an
acceleration cap:

    a_f' = w^2 (v_raw - v_f) - 2 w a_f,   |a_f| <= max_accel,   v_f' = a_f     (w [rad/s])

so the commanded EE velocity v_f is continuous with bounded acceleration, and its jerk is
finite (w^2 |dv_raw| at a jump instead of |dv_raw| / dt^2). The filter starts at rest (the
arm's state at the start of a trial).

Safety (the same rules as the parent): on or inside the boundary (d <= d_min + guard_margin)
the filter may not lag the raw command's outward (radial) speed: the normal component of the
output is at least the raw one's, so the radial hold of d_min acts at once; only the tangential
part is smoothed there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..core.obstacles import Obstacle
from .base import MAX_GAIN_1_S, MAX_MARGIN_M, Clearances, PlannerOutput, bounded, cap_speed
from .boundary_following import BoundaryFollowingParams, BoundaryFollowingPlanner

CONTROL_PERIOD_S = 1.0 / 240.0
"""The period `plan` is called at [s]: the simulations' 240 Hz control step."""


MAX_ACCEL_M_S2 = 100.0
"""An EE acceleration cap above 10 g [m/s^2] caps nothing."""
MAX_CONTROL_PERIOD_S = 1.0
"""A call period above a second [s]."""


@dataclass(frozen=True)
class SmoothBoundaryFollowingParams(BoundaryFollowingParams):
    """The parent's parameters, plus the command filter: bandwidth w [rad/s], acceleration cap
    [m/s^2], the band beyond d_min where the radial safety override acts [m], the call period [s]."""

    smoothing_bandwidth: float = bounded(15.0, "rad/s", MAX_GAIN_1_S, "the 240 Hz control rate")
    """w [rad/s]; the filter's lag is ~2 / w."""
    max_accel: float = bounded(2.0, "m/s^2", MAX_ACCEL_M_S2, "beyond what the arms deliver")
    guard_margin: float = bounded(0.01, "m", MAX_MARGIN_M, "the arm reaches about 1.2 m")
    """[m] beyond d_min."""
    control_period: float = bounded(CONTROL_PERIOD_S, "s", MAX_CONTROL_PERIOD_S, "a control loop of 1 Hz")

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("smoothing_bandwidth", "max_accel", "control_period"):
            if getattr(self, name) <= 0.0:
                raise InputError(f"boundary-following-smooth.{name}", "must be > 0")
        if self.smoothing_bandwidth * self.control_period > 1.0:
            raise InputError("boundary-following-smooth.smoothing_bandwidth",
                             "times control_period must be <= 1 (the discrete filter would ring)")


class SmoothBoundaryFollowingPlanner(BoundaryFollowingPlanner):
    """BoundaryFollowingPlanner whose velocity command is smoothed (see the module docstring)."""

    name = "boundary-following-smooth"
    Params = SmoothBoundaryFollowingParams
    params: SmoothBoundaryFollowingParams

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.v_filtered_world = np.zeros_like(self.goal_world)   # v_f [m/s] (2-D or 3-D)
        self.a_filtered_world = np.zeros_like(self.goal_world)   # a_f [m/s^2]

    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle],
             clearances: Clearances | None = None) -> PlannerOutput:
        raw = super().plan(x_world, obstacles, clearances)
        v = self._filter(raw.v_des_world)
        v = self._keep_clear(x_world, obstacles, raw.v_des_world, v)
        return PlannerOutput(cap_speed(v, self.params.max_speed), raw.mode, raw.tangent, raw.normal)

    def _filter(self, v_raw: np.ndarray) -> np.ndarray:
        """One semi-implicit Euler step of the critically damped filter with the acceleration cap."""
        p = self.params
        w, dt = p.smoothing_bandwidth, p.control_period
        accel_rate = w * w * (v_raw - self.v_filtered_world) - 2.0 * w * self.a_filtered_world
        a = self.a_filtered_world + accel_rate * dt
        norm = math.sqrt(float(a @ a))
        if norm > p.max_accel:
            a = a * (p.max_accel / norm)
        self.a_filtered_world = a
        self.v_filtered_world = self.v_filtered_world + a * dt
        return np.array(self.v_filtered_world)

    def _keep_clear(self, x: np.ndarray, obstacles: Sequence[Obstacle], v_raw: np.ndarray,
                    v: np.ndarray) -> np.ndarray:
        """Within guard_margin of any boundary, the output moves outward at least as fast as v_raw."""
        out = v
        for obstacle in obstacles:
            d, n = obstacle.distance_and_normal(x)
            if d > self.d_min + self.params.guard_margin:
                continue
            shortfall = float(v_raw @ n) - float(out @ n)
            if shortfall > 0.0:
                out = out + shortfall * n
        if out is not v:
            self.v_filtered_world = np.array(out)
        return out
