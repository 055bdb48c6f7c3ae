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

Cost: each plan() call computes every obstacle's distance and normal once (on floats,
`Obstacle.distance_and_normal_floats`) and does its 3-vector arithmetic on tuples of floats
(core.floatvec); numpy arrays only where they are kept (PlannerOutput, x_tau, the frame).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core import floatvec as fv
from ..core.errors import InputError
from ..core.floatvec import FloatVec
from ..core.geometry import random_rotation
from ..core.obstacles import Obstacle
from ..core.planar_map import inflated_outline, joined_components, side_lengths_m
from .base import (
    MAX_GAIN_1_S,
    MAX_LENGTH_M,
    MAX_MARGIN_M,
    Clearances,
    Mode,
    Planner,
    PlannerOutput,
    PlannerParams,
    bounded,
    cap_speed_floats,
)
from .planar_barrier import barrier_filter
from .tangents import rotate_in_plane_floats, tangent_projection_floats

TANGENT_CHOICES = ("seed", "goal", "up")
COLLINEAR_SIN = 1e-3
"""`goal` tangent: below this sine of the angle between normal and goal direction, the three
points count as collinear and R decides the plane."""
UP_COLLINEAR_SIN = 0.05
"""`up` tangent: the goal plane only when the goal is more than ~3 deg off the line through
obstacle and robot; nearer, the vertical plane, so sensing noise cannot tilt the plane at random."""
PARALLEL_EPS = fv.PARALLEL_EPS
WORLD_UP: FloatVec = (0.0, 0.0, 1.0)
AWAY_WEIGHT = 0.5
"""`up` tangent: weight of the horizontal robot-base-to-obstacle direction against +z."""
LOOP_DEPART_FRACTION = 1.0
"""Loop detection: the robot must first get this many d_min from the hit point ..."""
LOOP_RETURN_FRACTION = 0.25
"""... and then come back within this many d_min of it, still following, to count as a loop."""
PLANAR_HULL_MARGIN_M = 0.01
"""2-D side choice: x is pushed this far [m] outside the d_min outline before the hull is taken."""
SIDE_TIE_FRACTION = 1e-3
"""2-D side choice: ways round within this fraction of each other tie (the outline's polygon
error is larger; a seeded side then)."""
LOOP_WINDING_RAD = 2.0 * math.pi
"""2-D loop detection: following has turned this far round the followed obstacle (one circuit)."""
GO_TO_GOAL, FOLLOW = Mode.GO_TO_GOAL, Mode.FOLLOW_BOUNDARY
"""The modes as module names (an enum member looked up on its class costs ~0.1 us a step)."""


@dataclass(frozen=True)
class BoundaryFollowingParams(PlannerParams):
    """Fat guard eps [m], tangent plane choice, look-ahead L [m], radial and plane gains [1/s]."""

    fat_guard: float = bounded(0.01, "m", MAX_MARGIN_M, "the arm reaches about 1.2 m")   # eps [m]
    tangent: str = "up"            # seed | goal | up
    lookahead: float = bounded(0.1, "m", MAX_LENGTH_M, "the scenarios' coordinate bound")
    """L [m]; 0 is the write-up's automaton exactly."""
    radial_gain: float = bounded(10.0, "1/s", MAX_GAIN_1_S, "the 240 Hz control rate")
    """Holds |x - c| at d_min while following [1/s]."""
    plane_gain: float = bounded(10.0, "1/s", MAX_GAIN_1_S, "the 240 Hz control rate")
    """Pulls x back into the following plane [1/s]."""
    lookahead_plane: float = bounded(3.0, "m", MAX_LENGTH_M, "the scenarios' coordinate bound")
    """L [m] in a 2-D scenario (the Husky's scale: ~10x the arm's)."""
    turn_rate_limit: float = bounded(0.0, "rad/s", MAX_GAIN_1_S, "the 240 Hz control rate")
    """2-D: the robot's yaw-rate limit [rad/s] (0: none, the point)."""
    turn_lookahead: float = bounded(0.5, "m", MAX_LENGTH_M, "the scenarios' coordinate bound")
    """2-D: how far ahead [m] the boundary's turn is read."""
    dip_brake: float = bounded(0.02, "m", MAX_MARGIN_M, "the arm reaches about 1.2 m")
    """2-D: the speed along the boundary falls to 0 this far [m] inside d_min (0: no brake)."""
    barrier_rate: float = bounded(10.0, "1/s", MAX_GAIN_1_S, "the 240 Hz control rate")
    """2-D: every command keeps n . v >= -rate (d - d_min) for every obstacle
    (planners.planar_barrier; 0: no filter). Equal to radial_gain, the followed boundary's row
    is met by the follower's own radial term."""
    clearance_margin: float = bounded(0.0, "m", MAX_MARGIN_M, "the arm reaches about 1.2 m")
    """2-D: the planner works with d_min + this [m] (following, leaving, the barrier): room for a
    robot whose controlled point lags its command (the trial sets it for the dynamic Husky)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.tangent not in TANGENT_CHOICES:
            raise InputError("boundary-following.tangent",
                             f"unknown tangent {self.tangent!r}; use one of {list(TANGENT_CHOICES)}")


class BoundaryFollowingPlanner(Planner):
    """See the module docstring. State: mode, followed obstacle, x_tau, plane."""

    name = "boundary-following"
    Params = BoundaryFollowingParams
    params: BoundaryFollowingParams

    def __init__(self, goal_world: np.ndarray, d_min: float, params: BoundaryFollowingParams | None = None,
                 robot_base_world: np.ndarray | None = None) -> None:
        super().__init__(goal_world, d_min, params, robot_base_world)
        if self.goal_world.shape[0] == 2:
            self.d_min += self.params.clearance_margin     # the d_min it plans with [m]
        self._goal: FloatVec = tuple(self.goal_world.tolist())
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
        self._e1: FloatVec = (0.0,) * dim                # entry normal n0
        self._e2: FloatVec = (0.0,) * dim                # entry tangent: r projected on n0's tangent space
        self._plane_offset: FloatVec = (0.0,) * dim      # a point of the plane, relative to the centre [m]
        self.x_hit_world: FloatVec | None = None     # where the boundary was first reached
        self._left_hit = False
        self._v_prev: FloatVec = (0.0,) * dim          # last command [m/s]
        self._members: tuple[int, ...] = ()          # 2-D: the followed obstacle's component
        self._obstacles_now: Sequence[Obstacle] = ()  # 2-D: this step's obstacles (the corner look-ahead)
        self._anchor: FloatVec = (0.0,) * dim        # 2-D: the centre the winding is counted round [m]
        self._angle = 0.0                            # 2-D: last angle of x round the anchor [rad]
        self.winding_rad = 0.0                       # 2-D: angle turned round the anchor while following [rad]

    @property
    def frame_e1_world(self) -> np.ndarray:
        """The following plane's e1, the entry normal n0 (dim,); a copy (assign, don't write into)."""
        return np.array(self._e1)

    @frame_e1_world.setter
    def frame_e1_world(self, value: np.ndarray) -> None:
        self._e1 = tuple(np.asarray(value, dtype=float).tolist())

    @property
    def frame_e2_world(self) -> np.ndarray:
        """The following plane's e2 (dim,), the reference projected on n0's tangent space; a copy."""
        return np.array(self._e2)

    @frame_e2_world.setter
    def frame_e2_world(self, value: np.ndarray) -> None:
        self._e2 = tuple(np.asarray(value, dtype=float).tolist())

    @property
    def plane_offset_from_obstacle(self) -> np.ndarray:
        """A point of the following plane relative to the followed obstacle's centre [m]; a copy."""
        return np.array(self._plane_offset)

    @plane_offset_from_obstacle.setter
    def plane_offset_from_obstacle(self, value: np.ndarray) -> None:
        self._plane_offset = tuple(np.asarray(value, dtype=float).tolist())

    @property
    def lookahead_m(self) -> float:
        """The look-ahead L [m] for this scenario's dimension."""
        return self.params.lookahead_plane if self.goal_world.shape[0] == 2 else self.params.lookahead

    # -- guards -----------------------------------------------------------------------------
    def _blocked(self, x: FloatVec, to_goal: FloatVec, obstacle: Obstacle, d: float, n: FloatVec) -> bool:
        """Whether `obstacle` (distance d [m], normal n at x) blocks the way to the goal: on its
        boundary heading inwards, or the straight line passes within d_min inside the look-ahead."""
        if d <= self.d_min:
            return fv.dot(n, to_goal) < 0.0              # on the boundary heading inwards
        if d > self.d_min + self.lookahead_m:
            return False
        return obstacle.segment_clearance_floats(x, self._goal) < self.d_min

    def _reference(self, n: FloatVec, to_goal: FloatVec, obstacle: Obstacle) -> FloatVec:
        """The reference direction r whose projection onto n's tangent space starts the
        following (see the module docstring); never (nearly) parallel to n."""
        tangent = self.params.tangent
        if tangent in ("goal", "up"):
            collinear_sin = COLLINEAR_SIN if tangent == "goal" else UP_COLLINEAR_SIN
            t_goal, norm = tangent_projection_floats(to_goal, n)
            if norm > collinear_sin * fv.norm(to_goal):
                if tangent == "up" and len(n) == 3 and fv.dot(t_goal, self._up_preference(obstacle)) < 0.0:
                    return fv.scale(-1.0, to_goal)              # same plane, the other way round
                return to_goal
        if len(n) == 2:
            return (-self.side_sign * n[1], self.side_sign * n[0])   # collinear: the seeded side
        if tangent == "up":
            for r in (WORLD_UP, self._up_preference(obstacle)):
                if tangent_projection_floats(r, n)[1] > COLLINEAR_SIN:
                    return r
        r_seed = fv.mat_vec(self.rotation.tolist(), n)
        if tangent_projection_floats(r_seed, n)[1] > COLLINEAR_SIN:
            return r_seed
        # R n parallel to n (R's axis along n): any axis not parallel to n will do.
        magnitudes = [abs(c) for c in n]
        axis = magnitudes.index(min(magnitudes))
        return tuple(1.0 if i == axis else 0.0 for i in range(3))

    def _set_frame(self, n: FloatVec, to_goal: FloatVec, obstacle: Obstacle) -> None:
        """The following plane's orthonormal pair: e1 = n, e2 = the reference's projection."""
        self._e1 = n
        self._e2 = tangent_projection_floats(self._reference(n, to_goal, obstacle), n)[0]

    def _up_preference(self, obstacle: Obstacle) -> FloatVec:
        """+z plus AWAY_WEIGHT times the horizontal unit direction from the robot's base (the
        iiwa's shoulder axis stands on it) to the obstacle."""
        away = fv.sub(obstacle.center_world.tolist(), self.robot_base_world.tolist())
        away_unit, norm = fv.unit((away[0], away[1], 0.0))
        return fv.combine(1.0, WORLD_UP, AWAY_WEIGHT, away_unit) if norm > PARALLEL_EPS else WORLD_UP

    def _enter(self, k: int, x: FloatVec, n: FloatVec, to_goal: FloatVec, obstacle: Obstacle,
               obstacles: Sequence[Obstacle] = ()) -> None:
        self.mode = Mode.FOLLOW_BOUNDARY
        self.followed = k
        self.x_tau_world = np.array(x)
        self.goal_distance_at_entry = fv.norm(fv.sub(x, self._goal))
        if len(x) == 2 and obstacles:
            labels = joined_components(obstacles, self.d_min)
            self._members = tuple(j for j, label in enumerate(labels) if label == labels[k])
            self._anchor = tuple(obstacle.center_world.tolist())
            self._angle = math.atan2(x[1] - self._anchor[1], x[0] - self._anchor[0])
            self.winding_rad = 0.0
            self._e1 = n
            self._e2 = self._planar_side(x, n, to_goal, obstacle, obstacles)
        else:
            self._set_frame(n, to_goal, obstacle)
        self._plane_offset = fv.sub(x, obstacle.center_world.tolist())
        self.x_hit_world = None
        self._left_hit = False

    def _switch_to(self, old: int, k: int, obstacles: Sequence[Obstacle]) -> None:
        """Follow obstacle k of the union instead of `old`: same plane (point kept), side and x_tau."""
        plane_point = obstacles[old].center_world + self.plane_offset_from_obstacle
        self.followed = k
        self.plane_offset_from_obstacle = plane_point - obstacles[k].center_world

    def _planar_side(self, x: FloatVec, n: FloatVec, to_goal: FloatVec, obstacle: Obstacle,
                     obstacles: Sequence[Obstacle]) -> FloatVec:
        """2-D: the entry tangent e2 = +-(n turned by +90 deg), the side whose way round the convex
        hull of the followed component's d_min outlines to the goal is shorter (counter-clockwise
        round the obstacle: +); when x or the goal lies inside that hull (a pocket), or the two
        ways tie, the rule of `_reference` (the goal's side, or the seeded side when collinear)."""
        outline = np.vstack([inflated_outline(obstacles[j], self.d_min) for j in self._members])
        d, _ = obstacle.distance_and_normal_floats(x)
        push = max(0.0, self.d_min + PLANAR_HULL_MARGIN_M - d)     # x onto (just outside) the outline
        x_out = np.array(x) + push * np.array(n)
        lengths = side_lengths_m(x_out, self.goal_world, outline)
        left: FloatVec = (-n[1], n[0])
        if lengths is None or abs(lengths[0] - lengths[1]) <= SIDE_TIE_FRACTION * (lengths[0] + lengths[1]):
            return tangent_projection_floats(self._reference(n, to_goal, obstacle), n)[0]
        return left if lengths[0] <= lengths[1] else (n[1], -n[0])

    def _watch_loop(self, x: FloatVec, d: float) -> None:
        """Set `gave_up = "loop"` when following has gone once round: in 2-D when the angle of x
        round the followed obstacle's centre has turned by LOOP_WINDING_RAD since following began
        (any robot, any sim: it needs no return to a point); in 3-D on a return to the hit point
        (where the boundary was first reached, d <= d_min)."""
        if len(x) == 2:
            angle = math.atan2(x[1] - self._anchor[1], x[0] - self._anchor[0])
            self.winding_rad += math.remainder(angle - self._angle, 2.0 * math.pi)
            self._angle = angle
            if abs(self.winding_rad) >= LOOP_WINDING_RAD:
                self.gave_up = "loop"
            return
        if self.x_hit_world is None:
            if d <= self.d_min:
                self.x_hit_world = x
            return
        gap = fv.norm(fv.sub(x, self.x_hit_world))
        if gap > LOOP_DEPART_FRACTION * self.d_min:
            self._left_hit = True
        elif self._left_hit and gap < LOOP_RETURN_FRACTION * self.d_min:
            self.gave_up = "loop"

    def _may_leave(self, x: FloatVec, to_goal: FloatVec, n: FloatVec) -> bool:
        """Egerstedt's two rules with the fat guard: progress towards the goal since x_tau, and
        a clear shot past the followed boundary (normal n at x)."""
        eps = self.params.fat_guard
        progress = fv.norm(to_goal) < self.goal_distance_at_entry - eps
        clear_shot = fv.dot(n, to_goal) > eps
        return progress and clear_shot

    # -- the step ---------------------------------------------------------------------------
    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle],
             clearances: Clearances | None = None) -> PlannerOutput:
        """Desired velocity at x [m/s]: GO_TO_GOAL, or FOLLOW_BOUNDARY of the union's surface;
        in 2-D through the barrier filter (planners.planar_barrier: no command carries x into any
        obstacle's d_min region). Each obstacle's distance and normal at x is computed once, on
        floats (or given)."""
        x: FloatVec = tuple(x_world.tolist())
        if clearances is None:
            clearances = [obstacle.distance_and_normal_floats(x) for obstacle in obstacles]
        out = self._plan_step(x, obstacles, clearances)
        p = self.params
        if len(x) == 2 and p.barrier_rate > 0.0:
            v_des: FloatVec = tuple(out.v_des_world.tolist())
            v = barrier_filter(v_des, clearances, self.d_min, p.barrier_rate)
            if v is not v_des:
                self._v_prev = v = cap_speed_floats(v, p.max_speed)
                out.v_des_world = np.array(v)
        return out

    def _plan_step(self, x: FloatVec, obstacles: Sequence[Obstacle], clearances: Clearances) -> PlannerOutput:
        """The automaton's step at x [m] (floats), before the barrier filter."""
        to_goal = fv.sub(self._goal, x)
        self._obstacles_now = obstacles
        if self.mode == FOLLOW and self.followed is not None:
            d, n = self._nearest_of_union(x, obstacles, clearances, self.followed)
            if self._may_leave(x, to_goal, n) and self._clear_of_union(to_goal, clearances):
                leave = not any(self._blocked(x, to_goal, obstacles[k], *clearances[k])
                                for k in self._component(obstacles, self.followed))
            else:
                leave = False
            if leave:
                self.mode = Mode.GO_TO_GOAL
                self.followed = None
            else:
                self._watch_loop(x, d)
                out = self._follow(x, d, n, obstacles[self.followed])
                return self._hand_over(x, to_goal, obstacles, clearances, out)
        blocking = [k for k, (obstacle, (d, n)) in enumerate(zip(obstacles, clearances))
                    if self._blocked(x, to_goal, obstacle, d, n)]
        if blocking:
            k = min(blocking, key=lambda j: clearances[j][0]) if len(x) == 2 else blocking[0]   # 2-D: the nearest
            d, n = clearances[k]
            self._enter(k, x, n, to_goal, obstacles[k], obstacles)
            return self._follow(x, d, n, obstacles[k])
        v = cap_speed_floats(fv.scale(self.params.attractive_gain, to_goal), self.params.max_speed)
        return PlannerOutput(np.array(v), GO_TO_GOAL)

    def _nearest_of_union(self, x: FloatVec, obstacles: Sequence[Obstacle],
                          clearances: Sequence[tuple[float, FloatVec]], followed: int) -> tuple[float, FloatVec]:
        """Distance [m] and normal of the followed surface of the union (2-D): the followed obstacle's,
        unless another one's surface is nearer and within d_min + eps while the robot is on the
        followed boundary too (a concave corner) or heading into the other (then that one is
        followed; an obstacle merely passed on the way to the followed one is not). Within the
        followed one's component (touching boxes) the side and x_tau are kept; a separate
        obstacle starts a new episode (its own x_tau and side), as on first contact."""
        d, n = clearances[followed]
        if len(x) == 3:                 # 3-D: the hand-over below (today's rule) instead
            return d, n
        best = followed
        band = self.d_min + self.params.fat_guard
        on_boundary = d <= band
        for j, (d_j, n_j) in enumerate(clearances):
            if j != followed:
                heading_in = fv.dot(self._v_prev, n_j) < 0.0
                if d_j < d and d_j <= band and (on_boundary or heading_in):
                    d, n, best = d_j, n_j, j
        if best == followed:
            return d, n
        if best in self._component(obstacles, followed):
            self._switch_to(followed, best, obstacles)
        else:                           # a separate obstacle: it gets its own x_tau and side
            self._enter(best, x, n, fv.sub(self._goal, x), obstacles[best], obstacles)
        return d, n

    def _component(self, obstacles: Sequence[Obstacle], followed: int) -> list[int]:
        """The obstacles joined to the followed one: transitively, those whose bounding balls
        come within 2 d_min of each other's (touching boxes of a U; never two obstacles of a
        clutter suite, whose inflated bounding balls are kept apart). 2-D: the exact component
        found when following began (core.planar_map.joined_components)."""
        if len(self._goal) == 2 and followed in self._members:
            return list(self._members)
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

    def _clear_of_union(self, to_goal: FloatVec, clearances: Sequence[tuple[float, FloatVec]]) -> bool:
        """The clear shot for the union: the goal lies outside every boundary the robot is on
        (d <= d_min + eps), not only the followed one's -- in a concave corner both count."""
        band = self.d_min + self.params.fat_guard
        if len(to_goal) == 2:           # 2-D: judged against the followed component only
            return not any(clearances[j][0] <= band and fv.dot(clearances[j][1], to_goal) <= self.params.fat_guard
                           for j in self._members)
        return not any(d <= band and fv.dot(n, to_goal) <= self.params.fat_guard for d, n in clearances)

    def _hand_over(self, x: FloatVec, to_goal: FloatVec, obstacles: Sequence[Obstacle],
                   clearances: Sequence[tuple[float, FloatVec]], out: PlannerOutput) -> PlannerOutput:
        """In 3-D, while following one obstacle, meeting another one's boundary head-on (the
        command heads into it) starts following that one instead, with its own x_tau and plane.
        In 2-D the union rule alone decides (the side must be kept)."""
        if len(x) == 2 or len(obstacles) == 1:
            return out
        v = out.v_des_world.tolist()
        for j, (d_j, n_j) in enumerate(clearances):
            if j != self.followed and d_j <= self.d_min and fv.dot(v, n_j) < 0.0:
                self._enter(j, x, n_j, to_goal, obstacles[j])
                return self._follow(x, d_j, n_j, obstacles[j])
        return out

    def _follow(self, x: FloatVec, d: float, n: FloatVec, obstacle: Obstacle) -> PlannerOutput:
        """Velocity along the boundary in the following plane [m/s]."""
        if len(x) == 3:
            return self._follow_3d(x, d, n, obstacle)
        p = self.params
        tangent, norm = rotate_in_plane_floats(n, self._e1, self._e2)
        if norm <= PARALLEL_EPS:                         # n along the plane normal: re-plan
            self._set_frame(n, fv.sub(self._goal, x), obstacle)
            tangent = rotate_in_plane_floats(n, self._e1, self._e2)[0]
        excess = d - self.d_min
        if excess > 0.0:
            # Head along the tangent from x to the boundary (ball of radius R round the centre).
            radius = obstacle.curvature_radius_m + self.d_min
            sin_a = radius / (radius + excess)
            cos_a = math.sqrt(max(0.0, 1.0 - sin_a * sin_a))
            v = fv.scale(p.max_speed, fv.combine(sin_a, tangent, -cos_a, n))
        else:
            speed = p.max_speed
            if len(x) == 2:
                brake = max(0.0, 1.0 + excess / p.dip_brake) if p.dip_brake > 0.0 else 1.0
                speed *= self._corner_factor(x, tangent) * brake
            v = fv.combine(speed, tangent, -(p.radial_gain * excess), n)
        if len(x) == 3:
            v = fv.combine(1.0, v, -p.plane_gain, self._off_plane(x, obstacle))
        self._v_prev = v = cap_speed_floats(v, p.max_speed)
        return PlannerOutput(np.array(v), FOLLOW, tangent, n)

    def _follow_3d(self, x: FloatVec, d: float, n: FloatVec, obstacle: Obstacle) -> PlannerOutput:
        """`_follow` in 3-D with its float helpers written out (rotate_in_plane_floats, fv.combine,
        fv.scale, cap_speed_floats: the same operations in the same order, without ten calls)."""
        p = self.params
        n0, n1, n2 = n
        (a0, a1, a2), (b0, b1, b2) = self._e1, self._e2
        k1, k2 = n0 * a0 + n1 * a1 + n2 * a2, -(n0 * b0 + n1 * b1 + n2 * b2)     # n . e1, -(n . e2)
        c0, c1, c2 = k1 * b0 + k2 * a0, k1 * b1 + k2 * a1, k1 * b2 + k2 * a2
        norm = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        if norm > PARALLEL_EPS:
            tangent: FloatVec = (c0 / norm, c1 / norm, c2 / norm)
        else:                                            # n along the plane normal: re-plan
            self._set_frame(n, fv.sub(self._goal, x), obstacle)
            tangent = rotate_in_plane_floats(n, self._e1, self._e2)[0]
        t0, t1, t2 = tangent
        excess = d - self.d_min
        if excess > 0.0:
            # Head along the tangent from x to the boundary (ball of radius R round the centre).
            radius = obstacle.curvature_radius_m + self.d_min
            sin_a = radius / (radius + excess)
            cos_a = -math.sqrt(max(0.0, 1.0 - sin_a * sin_a))
            speed = p.max_speed
            v0, v1, v2 = (speed * (sin_a * t0 + cos_a * n0), speed * (sin_a * t1 + cos_a * n1),
                          speed * (sin_a * t2 + cos_a * n2))
        else:
            speed, radial = p.max_speed, -(p.radial_gain * excess)
            v0, v1, v2 = speed * t0 + radial * n0, speed * t1 + radial * n1, speed * t2 + radial * n2
        o0, o1, o2 = self._off_plane(x, obstacle)
        pull = -p.plane_gain
        v0, v1, v2 = 1.0 * v0 + pull * o0, 1.0 * v1 + pull * o1, 1.0 * v2 + pull * o2
        length = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if length > p.max_speed:
            k = p.max_speed / length
            v0, v1, v2 = k * v0, k * v1, k * v2
        self._v_prev = v = (v0, v1, v2)
        return PlannerOutput(np.array(v), FOLLOW, tangent, n)

    def _corner_factor(self, x: FloatVec, tangent: FloatVec) -> float:
        """2-D, with a turn-rate limit w [rad/s]: the speed fraction at which the robot can turn with
        the boundary. The boundary's tangent at the probe x + L t (L = turn_lookahead [m], read off
        the nearest obstacle of the followed component there) has turned by dtheta from t: at speed
        v that takes v dtheta / L [rad/s], so v <= w L / dtheta. A concave corner ahead (the next
        wall's tangent, ~90 deg) slows the robot down; a disc of radius rho only when w rho < v."""
        p = self.params
        if p.turn_rate_limit <= 0.0 or not self._members:
            return 1.0
        probe = fv.combine(1.0, x, p.turn_lookahead, tangent)
        near = min((self._obstacles_now[j].distance_and_normal_floats(probe) for j in self._members),
                   key=lambda dn: dn[0])
        ahead = rotate_in_plane_floats(near[1], self._e1, self._e2)[0]
        turn = math.acos(max(-1.0, min(1.0, fv.dot(ahead, tangent))))
        if turn <= 0.0:
            return 1.0
        return min(1.0, p.turn_rate_limit * p.turn_lookahead / (turn * p.max_speed))

    def _off_plane(self, x: FloatVec, obstacle: Obstacle) -> FloatVec:
        """The part of x's offset [m] from the following plane's point that is normal to the plane
        (3-D): the plane gain pulls the robot back along it."""
        c0, c1, c2 = obstacle.center_world.tolist()
        o0, o1, o2 = self._plane_offset
        w0, w1, w2 = x[0] - (c0 + o0), x[1] - (c1 + o1), x[2] - (c2 + o2)
        (a0, a1, a2), (b0, b1, b2) = self._e1, self._e2
        k1, k2 = w0 * a0 + w1 * a1 + w2 * a2, w0 * b0 + w1 * b1 + w2 * b2       # w . e1, w . e2
        # w - (w . e1) e1 - (w . e2) e2, inlined (fv.combine twice rounds exactly the same)
        return (w0 - k1 * a0 - k2 * b0, w1 - k1 * a1 - k2 * b1, w2 - k1 * a2 - k2 * b2)
