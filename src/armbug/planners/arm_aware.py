"""The pure halves of the arm-aware planners (`arm-aware`, `rrt-connect`).

A planner sees data only. What needs the robot model -- link clearances, joint-space plans,
collision checks -- is the supervisor's (armbug.supervisors), which hands these planners the
choices it made: `steer` (the following direction the whole arm can take) and `resume`
(back to reactive after a tracked joint-space path).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..core.floatvec import FloatVec
from ..core.obstacles import Obstacle
from .base import Clearances, Mode, PlannerOutput, attractive_velocity, cap_speed
from .boundary_following import BoundaryFollowingParams, BoundaryFollowingPlanner
from .go_to_goal import GoToGoalPlanner
from .tangents import tangent_projection

STEER_PARALLEL_SIN = 1e-3
"""A steering direction within this sine of the obstacle normal cannot fix a plane."""
SLIDE_MIN_SIN = 0.1
"""Slide (servo with the inward part removed) unless the goal lies within ~6 deg of dead
behind the obstacle (sine of the angle between -n and the goal direction below this): then
boundary following decides the way round (the seed experiment's head-on case)."""
SLIDE_GAIN_1_S = 10.0
"""Within the look-ahead, the speed towards an obstacle is at most this times the distance
left to d_min [1/s]: the QP's own bound on the EE point (approach gain 0.5 m/s over its
0.05 m influence), so that with the QP the slide adds no detour of its own (3 s^-1 gave
1.042 median path/straight on `clutter` against 1.039 at 10; docs/results/clutter.md)."""


class ArmAwarePlanner(BoundaryFollowingPlanner):
    """Boundary following whose following plane the arm-aware supervisor may re-choose.

    Same automaton and parameters as boundary-following; `steer(direction)` sets the following
    plane's frame (e1 = n, e2 = `direction`'s component normal to n), so that the tangent
    points along that component."""

    name = "arm-aware"
    Params = BoundaryFollowingParams
    seen_obstacles: Sequence[Obstacle] | None = None
    """The obstacles of the last `plan` call (where the supervisor plans)."""

    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle],
             clearances: Clearances | None = None) -> PlannerOutput:
        """Boundary following when it is following (or a head-on approach starts it); otherwise
        the attractive velocity slid along every obstacle it would head into: within the
        look-ahead its speed towards an obstacle is capped by SLIDE_GAIN_1_S (d - d_min), its
        tangential part kept (the shortest way past, as a whole-arm servo slides). Keeps
        `obstacles` as `seen_obstacles` (where the supervisor plans: they may move)."""
        self.seen_obstacles = obstacles
        if self.mode == Mode.FOLLOW_BOUNDARY:
            return super().plan(x_world, obstacles, clearances)
        v = attractive_velocity(x_world, self.goal_world, self.params)
        to_goal = self.goal_world - x_world
        goal_m = math.sqrt(float(to_goal @ to_goal))
        for obstacle in obstacles:
            d, n = obstacle.distance_and_normal(x_world)
            if d > self.d_min + self.lookahead_m or obstacle.segment_clearance_m(x_world, self.goal_world) \
                    >= self.d_min:
                continue
            inward = float(v @ n)
            sin_off = math.sqrt(max(0.0, 1.0 - (float(to_goal @ n) / max(goal_m, 1e-12)) ** 2))
            if sin_off < SLIDE_MIN_SIN:
                return super().plan(x_world, obstacles, clearances)
            allowed = -SLIDE_GAIN_1_S * max(d - self.d_min, 0.0)
            if inward < allowed:
                v = v + (allowed - inward) * n
        return PlannerOutput(cap_speed(v, self.params.max_speed), Mode.GO_TO_GOAL)

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new trial (no re-chosen plane pending)."""
        super().reset(rng)
        self._steered_at_world: np.ndarray | None = None
        self.seen_obstacles = None
        self.plan_rng = rng.spawn(1)[0]
        """The supervisor's joint-space planning draws from this child of the trial's generator
        (spawned: the planner's own stream is untouched)."""

    def steer(self, direction_world: np.ndarray, normal_world: np.ndarray,
              x_world: np.ndarray | None = None) -> bool:
        """Follow along `direction_world` (3,) round the boundary whose outward unit normal at
        the EE is `normal_world` (3,), in the plane through `x_world` [m] (the EE now; None:
        keep the plane's point); False when the direction is along the normal."""
        e2, norm = tangent_projection(direction_world, normal_world)
        if norm <= STEER_PARALLEL_SIN * math.sqrt(float(direction_world @ direction_world)):
            return False
        self.frame_e1_world = np.array(normal_world, dtype=float)
        self.frame_e2_world = e2
        self._steered_at_world = None if x_world is None else np.array(x_world, dtype=float)
        return True

    def _follow(self, x: FloatVec, d: float, n: FloatVec, obstacle: Obstacle) -> PlannerOutput:
        """Boundary following; after a `steer`, the following plane passes through where the
        EE was when it was re-chosen (not through the stale entry point)."""
        if self._steered_at_world is not None:
            self.plane_offset_from_obstacle = self._steered_at_world - obstacle.center_world
            self._steered_at_world = None
        return super()._follow(x, d, n, obstacle)

    def resume(self) -> None:
        """Back to GO_TO_GOAL after the supervisor moved the arm (its entry point is stale)."""
        self.mode = Mode.GO_TO_GOAL
        self.followed = None
        self.goal_distance_at_entry = math.inf


class RrtConnectPlanner(GoToGoalPlanner):
    """`rrt-connect`: the supervisor plans in joint space and tracks the plan; this planner
    only finishes the approach (the attractive potential) if the plan ends short of the goal."""

    name = "rrt-connect"

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new trial; `plan_rng` as in ArmAwarePlanner.reset."""
        super().reset(rng)
        self.plan_rng = rng.spawn(1)[0]

    def resume(self) -> None:
        """Nothing to reset: go-to-goal keeps no state."""
