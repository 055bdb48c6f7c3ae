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

One tangent rule for both dimensions, no cross product (`rotate_in_plane`): when following
begins, the reference direction r (below) is projected onto the obstacle's tangent space at the
entry normal n0; n0 and that projection e2 = unit(r - (r.n0) n0) span the following plane, and
the tangent at every later normal n is n turned by +90 deg in that oriented plane,

  t = (n . e1) e2 - (n . e2) e1,      e1 = n0.

In the plane (2-D) span(e1, e2) is the whole plane: the sign of e2 is the side (left or right
round the obstacle), kept while following. In 3-D this is (e1 x e2) x n, the write-up's
tangent of the plane with normal e1 x e2 -- the "longitudinal" great circle on a point's d_min
sphere -- and the robot is pulled back into that plane if it drifts out of it.

The reference r (`tangent`):
  seed -- the write-up: a fixed random rotation R (drawn once per trial from the trial's
          generator) turns the entry normal: r = R n0. In 2-D a seeded side.
  goal -- the write-up's improvement 1: r = x_goal - x, the plane through the obstacle, the
          robot and the goal (so the robot turns towards the goal); when the three are
          collinear, R (2-D: the seeded side).
  up   -- the default: over the top. r = +-(x_goal - x), the sign whose tangent points most
          along "up, then away from the arm" (+z, plus half the horizontal direction from the
          shoulder to the obstacle, which breaks the tie when the plane is vertical across the
          task plane); when collinear (every seed scenario: the obstacle is the midpoint),
          r = +z, detouring upwards. With the iiwa's elbow-up posture the links, which lie
          between shoulder and end effector, then stay clear of the obstacle; a random R sweeps
          them through it in ~40% of the seed trials, and the goal plane's shorter way does so
          whenever it passes underneath (benchmarks/tangent_choice.py; numbers in the README).
          In 2-D there is no "up": as `goal`.

Concave obstacles (several touching boxes, 2-D): the boundary followed is that of the union, the
closest surface over all obstacles -- when another obstacle's surface comes nearer than the
followed one's (within d_min + eps), it is followed instead: with the same plane, side and
x_tau when it is joined to the followed one (`_component`), as a new episode otherwise.
A return to within LOOP_RETURN_FRACTION d_min of the hit point after having left it by
LOOP_DEPART_FRACTION d_min, still following, sets `gave_up = "loop"`: the write-up's rules
would go round for ever (the trial stops with status `loop`). Leaving also
asks for the clear shot from every boundary the robot is on (a concave corner has two) and
that no obstacle joined to the followed one (`_component`) blocks the way on (the entry
test): else the robot could leave and start again at once with a fresh x_tau, shuttling
between the corners of a U's pocket. (A separate obstacle in the way does not hold it: it
leaves and heads for that one's tangent, as when it started.) With a
single ball (the seed suites) these two extra tests never differ from the write-up's.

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
LOOP_DEPART_FRACTION = 1.0
"""Loop detection: the robot must first get this many d_min from the hit point ..."""
LOOP_RETURN_FRACTION = 0.25
"""... and then come back within this many d_min of it, still following, to count as a loop."""


@dataclass(frozen=True)
class BoundaryFollowingParams(PlannerParams):
    """Fat guard eps [m], tangent plane choice, look-ahead L [m], radial and plane gains [1/s]."""

    fat_guard: float = 0.01        # eps [m]
    tangent: str = "up"            # seed | goal | up
    lookahead: float = 0.1         # L [m]; 0 is the write-up's automaton exactly
    radial_gain: float = 10.0      # holds |x - c| at d_min while following [1/s]
    plane_gain: float = 10.0       # pulls x back into the following plane [1/s]
    lookahead_plane: float = 3.0   # L [m] in a 2-D scenario (the Husky's scale: ~10x the arm's)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.tangent not in TANGENT_CHOICES:
            raise InputError("boundary-following.tangent",
                             f"unknown tangent {self.tangent!r}; use one of {list(TANGENT_CHOICES)}")


def _unit(v: np.ndarray) -> tuple[np.ndarray, float]:
    norm = math.sqrt(float(v @ v))
    return (v / norm if norm > PARALLEL_EPS else v), norm


def tangent_projection(r: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit projection of the reference direction r onto the tangent space of the unit normal
    n, r - (r . n) n, and the projection's length (|r| sin(angle(r, n)))."""
    return _unit(r - float(r @ n) * n)


def rotate_in_plane(n: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> tuple[np.ndarray, float]:
    """n turned by +90 deg in the oriented plane of the orthonormal pair (e1, e2) -- the unit
    tangent (n . e1) e2 - (n . e2) e1 -- and the length of n's in-plane part (2-D or 3-D)."""
    return _unit(float(n @ e1) * e2 - float(n @ e2) * e1)


def perpendicular_2d(n: np.ndarray) -> np.ndarray:
    """n turned by +90 deg (counter-clockwise) in the plane: [-n_y, n_x]."""
    return np.array([-n[1], n[0]])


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
        """New trial: draw R (3-D) and the collinear side (2-D, +1 left / -1 right) from `rng`."""
        dim = self.goal_world.shape[0]
        self.rotation = random_rotation(rng)   # the write-up's fixed R
        self.side_sign = 1.0 if dim == 3 or rng.random() < 0.5 else -1.0
        self.mode = Mode.GO_TO_GOAL
        self.followed: int | None = None
        self.gave_up = None
        self.x_tau_world = np.zeros(dim)
        self.goal_distance_at_entry = math.inf   # |x_tau - x_goal| [m]
        self.frame_e1_world = np.zeros(dim)      # entry normal n0
        self.frame_e2_world = np.zeros(dim)      # entry tangent: r projected on n0's tangent space
        self.plane_offset_from_obstacle = np.zeros(dim)   # a point of the plane, relative to the centre
        self.x_hit_world: np.ndarray | None = None   # where the boundary was first reached
        self._left_hit = False
        self._v_prev = np.zeros(dim)                  # last command [m/s]

    @property
    def lookahead_m(self) -> float:
        """The look-ahead L [m] for this scenario's dimension."""
        return self.params.lookahead_plane if self.goal_world.shape[0] == 2 else self.params.lookahead

    # -- guards -----------------------------------------------------------------------------
    def _blocked(self, x: np.ndarray, to_goal: np.ndarray, obstacle: Obstacle) -> tuple[bool, np.ndarray]:
        d, n = obstacle.distance_and_normal(x)
        if d <= self.d_min:
            return float(n @ to_goal) < 0.0, n          # on the boundary heading inwards
        if d > self.d_min + self.lookahead_m:
            return False, n
        return obstacle.segment_clearance_m(x, self.goal_world) < self.d_min, n

    def _reference(self, n: np.ndarray, to_goal: np.ndarray, obstacle: Obstacle) -> np.ndarray:
        """The reference direction r whose projection onto n's tangent space starts the
        following (see the module docstring); never (nearly) parallel to n."""
        tangent = self.params.tangent
        goal_sin = math.sqrt(float(to_goal @ to_goal))
        if tangent in ("goal", "up"):
            collinear_sin = COLLINEAR_SIN if tangent == "goal" else UP_COLLINEAR_SIN
            t_goal, norm = tangent_projection(to_goal, n)
            if norm > collinear_sin * goal_sin:
                if (tangent == "up" and n.shape[0] == 3
                        and float(t_goal @ self._up_preference(obstacle)) < 0.0):
                    return -to_goal                          # same plane, the other way round
                return to_goal
        if n.shape[0] == 2:
            return self.side_sign * perpendicular_2d(n)     # collinear: the seeded side
        if tangent == "up":
            for r in (WORLD_UP, self._up_preference(obstacle)):
                if tangent_projection(r, n)[1] > COLLINEAR_SIN:
                    return r
        r_seed = np.asarray(self.rotation @ n, dtype=float)
        if tangent_projection(r_seed, n)[1] > COLLINEAR_SIN:
            return r_seed
        # R n parallel to n (R's axis along n): any axis not parallel to n will do.
        return np.asarray(np.eye(3)[int(np.argmin(np.abs(n)))])

    def _set_frame(self, n: np.ndarray, to_goal: np.ndarray, obstacle: Obstacle) -> None:
        """The following plane's orthonormal pair: e1 = n, e2 = the reference's projection."""
        self.frame_e1_world = n.copy()
        self.frame_e2_world = tangent_projection(self._reference(n, to_goal, obstacle), n)[0]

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
        self._set_frame(n, to_goal, obstacle)
        self.plane_offset_from_obstacle = x - obstacle.center_world
        self.x_hit_world = None
        self._left_hit = False

    def _switch_to(self, old: int, k: int, obstacles: Sequence[Obstacle]) -> None:
        """Follow obstacle k of the union instead of `old`: same plane (point kept), side and x_tau."""
        plane_point = obstacles[old].center_world + self.plane_offset_from_obstacle
        self.followed = k
        self.plane_offset_from_obstacle = plane_point - obstacles[k].center_world

    def _watch_loop(self, x: np.ndarray, d: float) -> None:
        """Set `gave_up = "loop"` on a return to the hit point (where the boundary was first
        reached, d <= d_min) while following."""
        if self.x_hit_world is None:
            if d <= self.d_min:
                self.x_hit_world = x.copy()
            return
        gap = math.sqrt(float((x - self.x_hit_world) @ (x - self.x_hit_world)))
        if gap > LOOP_DEPART_FRACTION * self.d_min:
            self._left_hit = True
        elif self._left_hit and gap < LOOP_RETURN_FRACTION * self.d_min:
            self.gave_up = "loop"

    def _may_leave(self, x: np.ndarray, to_goal: np.ndarray, n: np.ndarray) -> bool:
        eps = self.params.fat_guard
        dist_goal = math.sqrt(float(to_goal @ to_goal))
        progress = dist_goal < self.goal_distance_at_entry - eps
        clear_shot = float(n @ to_goal) > eps
        return progress and clear_shot

    # -- the step ---------------------------------------------------------------------------
    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle]) -> PlannerOutput:
        """Desired velocity at x [m/s]: GO_TO_GOAL, or FOLLOW_BOUNDARY of the union's surface."""
        x = x_world
        to_goal = self.goal_world - x
        if self.mode == Mode.FOLLOW_BOUNDARY and self.followed is not None:
            d, n = self._nearest_of_union(x, obstacles, self.followed)
            if self._may_leave(x, to_goal, n) and self._clear_of_union(x, to_goal, obstacles):
                leave = not any(self._blocked(x, to_goal, obstacles[k])[0]
                                for k in self._component(obstacles, self.followed))
            else:
                leave = False
            if leave:
                self.mode = Mode.GO_TO_GOAL
                self.followed = None
            else:
                self._watch_loop(x, d)
                out = self._follow(x, d, n, obstacles[self.followed])
                return self._hand_over(x, to_goal, obstacles, out)
        for k, obstacle in enumerate(obstacles):
            blocked, n = self._blocked(x, to_goal, obstacle)
            if blocked:
                self._enter(k, x, n, to_goal, obstacle)
                return self._follow(x, obstacle.surface_distance_m(x), n, obstacle)
        return PlannerOutput(attractive_velocity(x, self.goal_world, self.params), Mode.GO_TO_GOAL)

    def _nearest_of_union(self, x: np.ndarray, obstacles: Sequence[Obstacle],
                          followed: int) -> tuple[float, np.ndarray]:
        """Distance [m] and normal of the followed surface of the union (2-D): the followed obstacle's,
        unless another one's surface is nearer and within d_min + eps while the robot is on the
        followed boundary too (a concave corner) or heading into the other (then that one is
        followed; an obstacle merely passed on the way to the followed one is not). Within the
        followed one's component (touching boxes) the side and x_tau are kept; a separate
        obstacle starts a new episode (its own x_tau and side), as on first contact."""
        d, n = obstacles[followed].distance_and_normal(x)
        if x.shape[0] == 3:             # 3-D: the hand-over below (today's rule) instead
            return d, n
        best = followed
        band = self.d_min + self.params.fat_guard
        on_boundary = d <= band
        for j, other in enumerate(obstacles):
            if j != followed:
                d_j, n_j = other.distance_and_normal(x)
                heading_in = float(self._v_prev @ n_j) < 0.0
                if d_j < d and d_j <= band and (on_boundary or heading_in):
                    d, n, best = d_j, n_j, j
        if best in self._component(obstacles, followed):
            if best != followed:
                self._switch_to(followed, best, obstacles)
        else:                           # a separate obstacle: it gets its own x_tau and side
            self._enter(best, x, n, self.goal_world - x, obstacles[best])
        return d, n

    def _component(self, obstacles: Sequence[Obstacle], followed: int) -> list[int]:
        """The obstacles joined to the followed one: transitively, those whose bounding balls
        come within 2 d_min of each other's (touching boxes of a U; never two obstacles of a
        clutter suite, whose inflated bounding balls are kept apart)."""
        members, frontier = [followed], [followed]
        while frontier:
            i = frontier.pop()
            for j, other in enumerate(obstacles):
                if j not in members:
                    gap = other.center_world - obstacles[i].center_world
                    reach = other.bounding_radius_m + obstacles[i].bounding_radius_m + 2.0 * self.d_min
                    if float(gap @ gap) <= reach * reach:
                        members.append(j)
                        frontier.append(j)
        return members

    def _clear_of_union(self, x: np.ndarray, to_goal: np.ndarray, obstacles: Sequence[Obstacle]) -> bool:
        """The clear shot for the union: the goal lies outside every boundary the robot is on
        (d <= d_min + eps), not only the followed one's -- in a concave corner both count."""
        band = self.d_min + self.params.fat_guard
        for obstacle in obstacles:
            d, n = obstacle.distance_and_normal(x)
            if d <= band and float(n @ to_goal) <= self.params.fat_guard:
                return False
        return True

    def _hand_over(self, x: np.ndarray, to_goal: np.ndarray, obstacles: Sequence[Obstacle],
                   out: PlannerOutput) -> PlannerOutput:
        """In 3-D, while following one obstacle, meeting another one's boundary head-on (the
        command heads into it) starts following that one instead, with its own x_tau and plane.
        In 2-D the union rule alone decides (the side must be kept)."""
        if x.shape[0] == 2:
            return out
        for j, other in enumerate(obstacles):
            if j == self.followed:
                continue
            d_j, n_j = other.distance_and_normal(x)
            if d_j <= self.d_min and float(out.v_des_world @ n_j) < 0.0:
                self._enter(j, x, n_j, to_goal, other)
                return self._follow(x, d_j, n_j, other)
        return out

    def _follow(self, x: np.ndarray, d: float, n: np.ndarray, obstacle: Obstacle) -> PlannerOutput:
        """Velocity along the boundary in the following plane [m/s]."""
        p = self.params
        tangent, norm = rotate_in_plane(n, self.frame_e1_world, self.frame_e2_world)
        if norm <= PARALLEL_EPS:                         # n along the plane normal: re-plan
            self._set_frame(n, self.goal_world - x, obstacle)
            tangent = rotate_in_plane(n, self.frame_e1_world, self.frame_e2_world)[0]
        excess = d - self.d_min
        if excess > 0.0:
            # Head along the tangent from x to the boundary (ball of radius R round the centre).
            radius = obstacle.curvature_radius_m + self.d_min
            sin_a = radius / (radius + excess)
            cos_a = math.sqrt(max(0.0, 1.0 - sin_a * sin_a))
            v = p.max_speed * (sin_a * tangent - cos_a * n)
        else:
            v = p.max_speed * tangent - (p.radial_gain * excess) * n
        if x.shape[0] == 3:                             # pull back into the following plane
            w = x - (obstacle.center_world + self.plane_offset_from_obstacle)
            e1, e2 = self.frame_e1_world, self.frame_e2_world
            v = v - p.plane_gain * (w - float(w @ e1) * e1 - float(w @ e2) * e2)
        self._v_prev = v = cap_speed(v, p.max_speed)
        return PlannerOutput(v, Mode.FOLLOW_BOUNDARY, tangent, n)
