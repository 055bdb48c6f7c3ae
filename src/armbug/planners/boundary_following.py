"""The hybrid boundary-following planner (the write-up's method, after Egerstedt's Bug-like
automaton).

GO_TO_GOAL (attractive potential) until the end effector meets the boundary -- the surface
at d_min from the obstacle -- with the goal behind it; then FOLLOW_BOUNDARY: move along the
boundary in a plane fixed when following began (a "longitudinal" great circle on the d_min
sphere of a point obstacle), holding the distance at d_min. Back to GO_TO_GOAL when both of
Egerstedt's rules hold, each shifted by the fat guard eps [m]:

  progress:    |x - x_goal| < |x_tau - x_goal| - eps   (x_tau: where following began)
  clear shot:  n . (x_goal - x) > eps                  (n: outward normal, obstacle -> x)

With several obstacles the rules apply to the one being followed; meeting another one's
boundary head-on while following hands over to that one (new x_tau and plane).

Tangent plane (`tangent`):
  seed -- the write-up: a fixed random rotation R (drawn once per trial from the trial's
          generator) turns the entry normal n0 into R n0; the plane has normal n0 x R n0.
  goal -- the write-up's improvement 1: the plane through the obstacle, the robot and the
          goal (so the robot turns towards the goal), falling back to R when collinear.
  up   -- the default: over the top. The plane through obstacle, robot and goal, turning the
          way whose tangent points most along "up, then away from the arm" (+z, plus half the
          horizontal direction from the shoulder to the obstacle, which breaks the tie when
          the plane is vertical across the task plane); when they are collinear (every seed
          scenario: the obstacle is the midpoint), the vertical plane, detouring upwards.
          With the iiwa's elbow-up posture the links, which lie between shoulder and end
          effector, then stay clear of the obstacle; a random R sweeps them through it in
          ~40% of the seed trials, and the goal plane's shorter way does so whenever it passes
          underneath (benchmarks/tangent_choice.py; numbers in the README). The plane holds
          the goal whenever it can, so the clear shot stays reachable.

Look-ahead (`lookahead` [m]): with 0 the automaton is the write-up's exactly -- following
starts on the boundary, head-on. With L > 0, following starts as soon as the straight line
to the goal is blocked and the boundary is nearer than L: the robot then heads along the
tangent from x to the boundary within the same plane (Tangent Bug), which is exactly the
boundary's tangent once on it, so the path is the shortest one round a ball.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..core.geometry import random_rotation
from ..core.obstacles import Obstacle
from .base import Mode, Planner, PlannerOutput, PlannerParams, attractive_velocity, cap_speed

TANGENT_CHOICES = ("seed", "goal", "up")
COLLINEAR_SIN = 1e-3
"""`goal` tangent: below this sine of the angle between normal and goal direction, the three
points count as collinear and R decides the plane."""
UP_COLLINEAR_SIN = 0.05
"""`up` tangent: the goal plane only when the goal is more than ~3 deg off the line through
obstacle and robot; nearer, the vertical plane, so sensing noise cannot tilt the plane at random."""
PARALLEL_EPS = 1e-9
WORLD_UP = np.array([0.0, 0.0, 1.0])
AWAY_WEIGHT = 0.5
"""`up` tangent: weight of the horizontal robot-base-to-obstacle direction against +z."""


@dataclass(frozen=True)
class BoundaryFollowingParams(PlannerParams):
    """Fat guard eps [m], tangent plane choice, look-ahead L [m], radial and plane gains [1/s]."""

    fat_guard: float = 0.01        # eps [m]
    tangent: str = "up"            # seed | goal | up
    lookahead: float = 0.1         # L [m]; 0 is the write-up's automaton exactly
    radial_gain: float = 10.0      # holds |x - c| at d_min while following [1/s]
    plane_gain: float = 10.0       # pulls x back into the following plane [1/s]

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.tangent not in TANGENT_CHOICES:
            raise InputError("boundary-following.tangent",
                             f"unknown tangent {self.tangent!r}; use one of {list(TANGENT_CHOICES)}")


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~10x more at this size)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _unit(v: np.ndarray) -> tuple[np.ndarray, float]:
    norm = math.sqrt(float(v @ v))
    return (v / norm if norm > PARALLEL_EPS else v), norm


class BoundaryFollowingPlanner(Planner):
    """See the module docstring. State: mode, followed obstacle, x_tau, plane."""

    name = "boundary-following"
    Params = BoundaryFollowingParams
    params: BoundaryFollowingParams

    def __init__(self, goal_world: np.ndarray, d_min: float, params: BoundaryFollowingParams | None = None,
                 robot_base_world: np.ndarray | None = None) -> None:
        super().__init__(goal_world, d_min, params, robot_base_world)
        self.rotation = np.eye(3)
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        self.rotation = random_rotation(rng)   # the write-up's fixed R
        self.mode = Mode.GO_TO_GOAL
        self.followed: int | None = None
        self.x_tau_world = np.zeros(3)
        self.goal_distance_at_entry = math.inf   # |x_tau - x_goal| [m]
        self.plane_normal_world = np.zeros(3)
        self.plane_offset_from_obstacle = np.zeros(3)   # a point of the plane, relative to the centre
        self._plane_offset_list = [0.0, 0.0, 0.0]

    # -- guards -----------------------------------------------------------------------------
    def _blocked(self, x: np.ndarray, to_goal: np.ndarray, obstacle: Obstacle) -> tuple[bool, np.ndarray]:
        d, n = obstacle.distance_and_normal(x)
        if d <= self.d_min:
            return float(n @ to_goal) < 0.0, n          # on the boundary heading inwards
        if d > self.d_min + self.params.lookahead:
            return False, n
        return obstacle.segment_clearance_m(x, self.goal_world) < self.d_min, n

    def _choose_plane(self, n: np.ndarray, to_goal: np.ndarray, obstacle: Obstacle) -> np.ndarray:
        """Unit normal p of the following plane; the robot then moves along t = p x n."""
        tangent = self.params.tangent
        if tangent in ("goal", "up"):
            p, norm = _unit(cross3(n, to_goal))            # t = p x n turns towards the goal
            collinear_sin = COLLINEAR_SIN if tangent == "goal" else UP_COLLINEAR_SIN
            if norm > collinear_sin * math.sqrt(float(to_goal @ to_goal)):
                if tangent == "up" and float(cross3(p, n) @ self._up_preference(obstacle)) < 0.0:
                    return -p                               # same plane, the other way round
                return p
        if tangent == "up":
            p, norm = _unit(cross3(n, WORLD_UP))
            if norm > COLLINEAR_SIN:
                return p
            p, norm = _unit(cross3(n, self._up_preference(obstacle)))
            if norm > COLLINEAR_SIN:
                return p
        p, norm = _unit(cross3(n, self.rotation @ n))
        if norm > COLLINEAR_SIN:
            return p
        # R n parallel to n (R's axis along n): any axis not parallel to n will do.
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        return _unit(cross3(n, helper))[0]

    def _up_preference(self, obstacle: Obstacle) -> np.ndarray:
        """+z plus AWAY_WEIGHT times the horizontal unit direction from the robot's base (the
        iiwa's shoulder axis stands on it) to the obstacle."""
        away = obstacle.center_world - self.robot_base_world
        away[2] = 0.0
        away_unit, norm = _unit(away)
        return WORLD_UP + AWAY_WEIGHT * away_unit if norm > PARALLEL_EPS else WORLD_UP

    def _enter(self, k: int, x: np.ndarray, n: np.ndarray, to_goal: np.ndarray, obstacle: Obstacle) -> None:
        self.mode = Mode.FOLLOW_BOUNDARY
        self.followed = k
        self.x_tau_world = x.copy()
        self.goal_distance_at_entry = math.sqrt(float((x - self.goal_world) @ (x - self.goal_world)))
        self.plane_normal_world = self._choose_plane(n, to_goal, obstacle)
        self.plane_offset_from_obstacle = x - obstacle.center_world
        self._plane_offset_list = self.plane_offset_from_obstacle.tolist()

    def _may_leave(self, x: np.ndarray, to_goal: np.ndarray, n: np.ndarray) -> bool:
        eps = self.params.fat_guard
        dist_goal = math.sqrt(float(to_goal @ to_goal))
        progress = dist_goal < self.goal_distance_at_entry - eps
        clear_shot = float(n @ to_goal) > eps
        return progress and clear_shot

    # -- the step ---------------------------------------------------------------------------
    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle]) -> PlannerOutput:
        x = x_world
        to_goal = self.goal_world - x
        if self.mode == Mode.FOLLOW_BOUNDARY and self.followed is not None:
            obstacle = obstacles[self.followed]
            d, n = obstacle.distance_and_normal(x)
            if self._may_leave(x, to_goal, n):
                self.mode = Mode.GO_TO_GOAL
                self.followed = None
            else:
                out = self._follow(x, d, n, obstacle)
                return self._hand_over(x, to_goal, obstacles, out)
        for k, obstacle in enumerate(obstacles):
            blocked, n = self._blocked(x, to_goal, obstacle)
            if blocked:
                self._enter(k, x, n, to_goal, obstacle)
                return self._follow(x, obstacle.surface_distance_m(x), n, obstacle)
        return PlannerOutput(attractive_velocity(x, self.goal_world, self.params), Mode.GO_TO_GOAL)

    def _hand_over(self, x: np.ndarray, to_goal: np.ndarray, obstacles: Sequence[Obstacle],
                   out: PlannerOutput) -> PlannerOutput:
        """While following one obstacle, meeting another one's boundary head-on (the command
        heads into it) starts following that one instead, with its own x_tau and plane."""
        for j, other in enumerate(obstacles):
            if j == self.followed:
                continue
            d_j, n_j = other.distance_and_normal(x)
            if d_j <= self.d_min and float(out.v_des_world @ n_j) < 0.0:
                self._enter(j, x, n_j, to_goal, other)
                return self._follow(x, d_j, n_j, other)
        return out

    def _follow(self, x: np.ndarray, d: float, n: np.ndarray, obstacle: Obstacle) -> PlannerOutput:
        """Velocity along the boundary in the following plane [m/s].

        Element-wise arithmetic runs on Python floats (the same IEEE operations numpy would do,
        in the same order, without its per-call cost); dot products stay numpy's."""
        p = self.params
        plane_n = self.plane_normal_world
        tangent, norm = _unit(cross3(plane_n, n))      # in the plane, perpendicular to n
        if norm <= PARALLEL_EPS:                         # n along the plane normal: re-plan
            self.plane_normal_world = plane_n = self._choose_plane(n, self.goal_world - x, obstacle)
            tangent = _unit(cross3(plane_n, n))[0]
        t0, t1, t2 = tangent.tolist()
        n0, n1, n2 = n.tolist()
        excess = d - self.d_min
        if excess > 0.0:
            # Head along the tangent from x to the boundary (ball of radius R round the centre).
            radius = obstacle.curvature_radius_m + self.d_min
            sin_a = radius / (radius + excess)
            cos_a = math.sqrt(max(0.0, 1.0 - sin_a * sin_a))
            speed = p.max_speed
            v0, v1, v2 = (speed * (sin_a * t0 - cos_a * n0), speed * (sin_a * t1 - cos_a * n1),
                          speed * (sin_a * t2 - cos_a * n2))
        else:
            radial = p.radial_gain * excess
            v0, v1, v2 = (p.max_speed * t0 - radial * n0, p.max_speed * t1 - radial * n1,
                          p.max_speed * t2 - radial * n2)
        c0, c1, c2 = obstacle.center_world.tolist()
        o0, o1, o2 = self._plane_offset_list
        x0, x1, x2 = x.tolist()
        off_plane = float(plane_n @ np.array([x0 - (c0 + o0), x1 - (c1 + o1), x2 - (c2 + o2)]))
        pull = p.plane_gain * off_plane
        q0, q1, q2 = plane_n.tolist()
        v = np.array([v0 - pull * q0, v1 - pull * q1, v2 - pull * q2])
        return PlannerOutput(cap_speed(v, p.max_speed), Mode.FOLLOW_BOUNDARY, tangent, n)
