"""The arm-aware supervisor: reactive first, a joint-space plan when the reactive planner stalls.

Each control step the trial loop asks `override(x, q)`. REACTIVE: the planner and the
controller act (None); a `StallDetector` watches progress over a window. On a stall while
following a boundary, the arm-aware planner's direction is re-chosen (at most
MAX_RECHOICES times in a row): CANDIDATE_DIRECTIONS tangents round the obstacle normal are
scored by the link clearance predicted PREDICT_STEP_M ahead (a damped pseudo-inverse step of
the whole arm in the checker's model) plus PROGRESS_WEIGHT times their progress towards the
goal, and the best one steers the planner. A stall after that -- or any stall not on a
boundary -- calls the global fallback: an OMPL RRT-Connect plan (supervisors.ompl_fallback)
from q or the configurations the arm passed BACKOFF_S earlier (one tree from all; a plan from
an earlier one is tracked by retracing the recorded joint path first), to the clear target
configuration -- then, if that finds nothing in FIRST_STAGE_CHECKS, to it or further clear
IK solutions of the target (seeded from the arm's configurations and from random ones) --
tracked (TRACKING: the plan is the QP's joint reference), then back to
REACTIVE -- for `arm-aware` as soon as the arm is past the wedge (hand-back: the EE is
HANDBACK_PROGRESS_M nearer the goal than where it stalled, the straight line to the goal keeps
d_min + HANDBACK_LINE_MARGIN_M, and every link keeps HANDBACK_ARM_MARGIN_M beyond its
clearance), at most MAX_HANDBACKS times per trial (then plans are tracked to their end).
Issue 24: states are checked on the links' convex hulls first (supervisors/clearance.py); an
attempt first tries to move the EE straight to the goal or through one via point by
differential IK (supervisors/ee_line.py, `arm-aware` only), then one straight joint motion to
the clear target configuration from where the arm is, from a backoff configuration or from the
oldest recorded one (after a retrace; the cheapest for the EE first, `_direct_plan`), then the
RRT-Connect stages. At the trial's first step `arm-aware` with the QP in a static scene looks
ahead (`_look_at_start`): when no EE line holds from the start configuration but the straight
joint segment to the clear target configuration does, with an EE path (after the smoothing
below) at most START_PLAN_MAX_RATIO times the straight line, that segment is tracked at once (the arm would
likely wedge; `planned_at_start`). A joint-space plan's vertices are
shortened for the EE's path (greedy vertex removal, then SHORTCUT_ATTEMPTS random shortcuts
seeded from the trial), then its knots moved for the EE's path within EE_SMOOTH_CHECKS checks
(`ee_smooth`; or, when that gains nothing, its corners rounded; supervisors/smoothing.py),
timed by TOPP-RA within the joint speed and acceleration limits and the EE speed cap
(supervisors/time_law.py), and tracked as the joint-velocity reference of the trial's QP
(supervisors/plan_tracking.py; `override` returns the reference, the QP keeps every link
clear). While a plan is tracked it is watched (the workcell's supervisors.plan_watch clock):
every WATCH_PERIOD_S the plan's states over the next WATCH_HORIZON_S of its time law are
checked (`PlanValidity`) against the moving obstacles where they will be when the arm gets
there (`obstacles_at(t)`: by default each obstacle of the world model `Obstacle.ahead` of now,
its prescribed motion or its sensed velocity held); a plan that a moving obstacle invalidates
-- when it is made, or later -- is dropped and the arm handed back to the reactive layer
(`replans` counts them).
OMPL is seeded from the planner's `plan_rng` (a child of the trial's generator). No plan
within the cap ends the trial as `no_path` (MAX_PLAN_FAILURES attempts; `rrt-connect`: one);
a stall after MAX_FALLBACKS fallbacks (less hand-backs) as `deadlock`. `rrt-connect` plans
at once.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.config import GOAL_TOLERANCE_M
from ..core.obstacles import Obstacle
from ..planners import Mode, Planner
from ..robots.ik import clear_ik_near, position_ik_near
from .clearance import ArmClearanceChecker
from .ee_line import follow_polyline, iter_candidate_polylines
from .ee_points import EePoints
from .ompl_fallback import LIMIT_MARGIN_RAD, STATE_RESOLUTION, JointPlan, densify, plan_joint_path, relaxed_validity
from .plan_tracking import ObstaclesAt, PlanTracker, PlanValidity
from .plan_watch import WATCH_HORIZON_S, WatchClock
from .smoothing import ee_length_m, ee_shortcut, ee_smooth, motion_valid, random_ee_shortcut, round_corners
from .time_law import TimedPlan, time_plan
from .tracking import StallDetector

PLANNING_TIME_CAP_S = 120.0
"""Wall time one joint-space planning attempt may take [s]: a safety net only, the attempt ends
on its budgets of validity checks (the same on any machine). It was 5 s: on a machine at load
average ~30 on 2 cores `clutter-hard` 9's one attempt took 67 s of wall time for its 12 246
checks and goal IK, and 5 s ended it (and 22's) as no_path there."""
MAX_FALLBACKS = 3
"""Joint-space plans per trial before a further stall ends it as a deadlock."""
MAX_PLAN_FAILURES = 2
"""Planning attempts that find nothing before the trial ends as `no_path` (after a failure the
reactive planner goes on, and the next stall plans again from where the arm is then)."""
MAX_RECHOICES = 1
"""Direction re-choices per stall before the fallback runs."""
CANDIDATE_DIRECTIONS = 8
"""Tangent directions scored at a re-choice, evenly round the obstacle normal."""
PREDICT_STEP_M = 0.05
"""How far ahead [m] of the EE a candidate direction's link clearance is predicted."""
PREDICT_WITHIN_M = 0.1
"""Clearance beyond the requirement that counts fully in a candidate's score [m]."""
PROGRESS_WEIGHT = 0.02
"""Score per unit of progress (cosine of the angle to the goal direction) [m]."""
PREDICT_DAMPING_M = 0.02
"""Damping of the prediction's pseudo-inverse step [m]."""
BACKOFF_S = (1.0, 2.0, 3.0, 4.0, 6.0)
"""How long ago [s] the arm was at the configurations a plan may also start from (one
RRT-Connect tree from all of them): a wedge is a narrow corner of joint space, a few seconds
back the arm was still in the open. A plan from one of them is tracked by first retracing the
recorded joint path back to it (executed, so clear)."""
HISTORY_S = max(BACKOFF_S)
"""How much of the recorded joint path [s] the supervisor keeps."""
GOAL_SEEDS = 3
"""Further goal configurations per attempt: the target's IK seeded from where the arm is and
from the first backoff configurations (their branches of the IK), where clear."""
RANDOM_GOALS = 4
"""... and up to this many more, once per trial, from random seeds (other branches) ..."""
RANDOM_GOAL_TRIES = 12
"""... of at most this many random IK seeds."""
TASK_STAGE_CHECKS = 200
"""Validity checks of an attempt's task-space stage: the EE straight to the goal, or through one
via point beside the line (supervisors/ee_line.py), from the arm's configuration."""
OWN_STAGE_CHECKS = 2000
"""Validity checks of an attempt's stage 0: from the arm's configuration alone (no retrace) to the
clear target configuration or the target's IK on the arm's own branch (the shortest joint path)."""
FIRST_STAGE_CHECKS = 6000
"""Validity checks of an attempt's first stage (the clear target configuration the only goal)."""
RETRACE_KNOT_S = 0.25
"""A retrace (the recorded path back to a backoff configuration) enters shortening as knots this
far apart [s] of the recording."""
SHORTCUT_ATTEMPTS = 150
"""Random shortcut attempts (EE path as the cost) on a joint-space plan after the greedy pass ..."""
SHORTCUT_CHECKS = 600
"""... within this many validity checks; then `smoothing.ee_smooth` moves its knots for the EE's path ..."""
EE_SMOOTH_CHECKS = 700
"""... within this many more (kept when it shortens the EE's path), its knots also keeping the
arm's self clearance plus SMOOTH_SELF_MARGIN_M [m] (the knots: the QP's self-clearance rows hold
a plan that folds the arm -- clutter-hard 9 timed out so) and LIMIT_MARGIN_RAD inside the joint limits."""
SMOOTH_SELF_MARGIN_M = 0.005
GOAL_EXTRA_CLEARANCE_M = 0.015
"""Those goals are moved in the null space to keep this much [m] beyond the arm clearance."""
GOAL_DISTINCT_RAD = 0.1
"""A further goal within this [rad] (every joint) of one already held is dropped."""
HANDBACK_PROGRESS_M = 0.05
"""Hand back to the reactive planner once the EE is this much [m] nearer the goal than where
the fallback was called ..."""
HANDBACK_FRACTION = 0.5
"""... or once this fraction of the plan's waypoints (after any retrace) has been tracked ..."""
HANDBACK_LINE_MARGIN_M = 0.02
"""... the straight line from the EE to the goal keeps d_min plus this [m] from every obstacle ..."""
HANDBACK_ARM_MARGIN_M = 0.015
"""... and every link keeps this much [m] beyond its clearance (mesh distances)."""
MAX_HANDBACKS = 2
"""Hand-backs per trial; after that a plan is tracked to its end (no ping-pong)."""
ACCEL_TIME_S = 0.25
"""The time law's joint acceleration limit: each joint's speed limit reached in this [s] (the
iiwa's datasheet gives no acceleration figure)."""
COMMAND_SPEED_FRACTION = 0.95
"""A tracked plan's command keeps the EE within this fraction of the speed cap (the dynamic
simulation's motors overshoot a command by a little)."""
START_PLAN_MAX_RATIO = 1.5
"""The look at the trial's start (`arm-aware`): when no EE line holds from the start
configuration but the straight joint segment from it to the clear target configuration is
valid, that segment, shortened and smoothed for the EE (`_shorten`), is tracked at once if its
EE path is at most this times the straight line -- clearly short: the reactive layer's paths
are 1.0-1.2 where it does not stall (it was 2.0 before the EE smoothing; at 2.0 smoothed plans of
1.6-2.0 would replace them) -- else the reactive layer goes on, and the fallback plans where it
stalls ..."""
START_PLAN_SMOOTH_RATIO = 2.5
"""... a segment whose EE path is over this times the straight line is not smoothed (on clutter
0-49 the smoothing shortened the start segments by 7-39 %: it would not come under
START_PLAN_MAX_RATIO)."""
DIRECT_STAGE_CHECKS = 400
"""Validity checks of an attempt's direct stage: straight joint segments to the clear target
configuration from the stall, the backoff configurations or the oldest recorded one."""
DIRECT_EE_SAMPLES = 9
"""States along a direct segment whose EE chords estimate its EE length (only to order the candidates)."""
SEED_BOUND = 2 ** 31
"""OMPL's seed is drawn from [0, SEED_BOUND) by the trial's generator."""


def _chord_length_m(states_rad: np.ndarray, ee_position: Callable[[np.ndarray], np.ndarray]) -> float:
    """The EE's polyline length [m] through the joint states (k, n) [rad] (chords only)."""
    x = np.array([ee_position(q) for q in states_rad])
    return float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))


@dataclass
class SupervisorCounters:
    """What the supervisor did: fallbacks, their tracked time [s], planning wall time [s],
    re-choices, hand-backs to the reactive planner before a plan's end, plans dropped because a
    moving obstacle invalidated them, whether a wall-time cap ended a planning attempt, the
    validity checks planning made (goals and smoothing included), the wall
    time [s] of the plans' time laws (TOPP-RA; not in the planning time), and the process CPU
    time [s] planning took (on a shared machine the wall time is this times the load's share)."""

    fallback_count: int = 0
    fallback_time_s: float = 0.0
    planning_time_s: float = 0.0
    planning_attempts: int = 0
    rechoices: int = 0
    handbacks: int = 0
    replans: int = 0
    planning_capped: bool = False
    planning_checks: int = 0
    time_law_time_s: float = 0.0
    planning_cpu_time_s: float = 0.0
    planned_at_start: bool = False


class ArmAwareSupervisor:
    """See the module docstring. `planner` is the trial's (arm-aware or rrt-connect) planner."""

    def __init__(self, planner: Planner, checker: ArmClearanceChecker, q_target_rad: np.ndarray, dt_s: float,
                 plan_at_start: bool, time_cap_s: float = PLANNING_TIME_CAP_S, look_at_start: bool = False,
                 pose_goal: bool = False) -> None:
        self.planner, self.checker = planner, checker
        self._ee_position = EePoints(checker.hulls)
        """q [rad] -> the EE point [m] (3,) (the checker's hull model: no PyBullet; remembered, as are
        the smoothing's sampled segments: supervisors/ee_points.py)."""
        self.q_target_rad = np.array(q_target_rad, dtype=float)
        self.pose_goal = pose_goal
        """q_target is a pose target's goal configuration (position and orientation): plans end there
        only (the position IK's other solutions have other orientations) and are tracked to their
        end (the reactive layer steers the position only)."""
        self.dt_s, self.time_cap_s = dt_s, time_cap_s
        self.stall = StallDetector(dt_s)
        self.tracker: PlanTracker | None = None
        self.validity = PlanValidity(checker)
        self.obstacles_at: ObstaclesAt | None = None
        """Trial time [s] -> the obstacles there, for watching a tracked plan (None: the world
        model's obstacles `ahead` of now: their prescribed motion or sensed velocity)."""
        self.ee_speed_cap_m_s = float(planner.params.max_speed)
        self.time_s = 0.0
        self._watch = WatchClock(dt_s)
        self.world: Sequence[Obstacle] | None = None
        """The obstacles as the robot knows them now (the trial's `observe`; else the planner's)."""
        self.pending_plan = plan_at_start
        self.pending_look = look_at_start and not plan_at_start
        """Look at the first step whether a joint plan from the start should replace the
        reactive layer (`_look_at_start`)."""
        self.status: str | None = None
        self.counters = SupervisorCounters()
        self._rechoices_in_row = 0
        self._failures = 0
        self._history: deque[np.ndarray] = deque(maxlen=int(round(HISTORY_S / dt_s)) + 1)
        seed_rng: np.random.Generator | None = getattr(planner, "plan_rng", None)
        self._seed = int(seed_rng.integers(SEED_BOUND)) if seed_rng is not None else None
        self._goal_rng = seed_rng if seed_rng is not None else np.random.default_rng(0)
        self._random_goals: list[np.ndarray] | None = None
        self._stalled_goal_m = math.inf
        self._plan_from = 0.0

    def override(self, x_world: np.ndarray, q_rad: np.ndarray) -> np.ndarray | None:
        """This step's joint-velocity reference [rad/s] when the supervisor drives the arm (the
        trial passes it to the QP, which keeps every link clear; a controller without joint
        references gets it as the command); None: the planner and controller act. Sets
        `status` when the trial must end. Called once per control step."""
        self.time_s += self.dt_s
        if self.tracker is not None:
            if self._watch.due() and not self._plan_clear():
                self._drop_plan()
                return None
            if self._may_hand_back(x_world, q_rad):
                self.counters.handbacks += 1
                self._end_tracking()
                return None
            return self._track(self.tracker, q_rad)
        self._history.append(np.array(q_rad, dtype=float))
        goal_m = float(np.linalg.norm(self.planner.goal_world - x_world))
        if self.pending_look:
            self.pending_look = False
            self._look_at_start(x_world, q_rad, goal_m)
            if self.tracker is not None:
                return self._track(self.tracker, q_rad)
        turning = self.pose_goal and goal_m <= GOAL_TOLERANCE_M     # at the position, the QP turns the EE: no stall
        if self.pending_plan or (self.stall.update(x_world, goal_m) and not turning):
            self.pending_plan = False
            self._stalled_goal_m = goal_m
            if self._rechoose(x_world, q_rad):
                return None
            self._fallback(q_rad)
            if self.tracker is not None:
                return self._track(self.tracker, q_rad)
        return None

    def skip(self) -> None:
        """Another supervisor (a pose finish) drove the arm this step: the clock runs on, the stall
        window restarts."""
        self.time_s += self.dt_s
        self.stall.clear()

    def _track(self, tracker: PlanTracker, q_rad: np.ndarray) -> np.ndarray:
        self.counters.fallback_time_s += self.dt_s
        qd = tracker.reference(q_rad)
        if tracker.done:
            self._end_tracking()
        return qd

    def observe(self, obstacles: Sequence[Obstacle]) -> None:
        """This step's world model: the obstacles as sensed now (true, or the sensor's estimates)."""
        self.world = obstacles

    def _world(self) -> Sequence[Obstacle] | None:
        if self.world is not None:
            return self.world
        seen: Sequence[Obstacle] | None = getattr(self.planner, "seen_obstacles", None)
        return seen

    def _plan_clear(self) -> bool:
        """The tracked plan is still clear over the watch's horizon of the obstacles where they
        will be (`obstacles_at`); static scenes pass at once."""
        world, tracker = self._world(), self.tracker
        if tracker is None or (self.obstacles_at is None and (world is None or not any(o.moving for o in world))):
            return True
        now_s, known = self.time_s, list(world or ())
        obstacles_at = self.obstacles_at or (
            lambda t: [o.at_time(o.time_s + t - now_s) if o.moving else o for o in known])
        return self.validity.first_invalid(tracker, now_s, obstacles_at, WATCH_HORIZON_S) is None

    def _drop_plan(self) -> None:
        """A moving obstacle invalidated the plan: back to the reactive layer."""
        self.counters.replans += 1
        self._end_tracking()

    def limit_command(self, qd_rad_s: np.ndarray, ee_jacobian: np.ndarray) -> np.ndarray:
        """A tracked plan's command (n,) [rad/s] scaled down so that the EE (Jacobian (3, n))
        stays within the planner's speed cap [m/s] (the time law keeps it; feedback and the
        QP's deflection may add a little). Not with a moving obstacle in the world model: there a
        clearance row may ask a link to get away at a least speed, which scaling would undo."""
        world = self._world()
        if world is not None and any(o.moving for o in world):
            return qd_rad_s
        speed, cap = float(np.linalg.norm(ee_jacobian @ qd_rad_s)), COMMAND_SPEED_FRACTION * self.ee_speed_cap_m_s
        out: np.ndarray = qd_rad_s * (cap / speed) if speed > cap else qd_rad_s
        return out

    def _end_tracking(self) -> None:
        """Back to REACTIVE: stall window and joint history cleared, the planner resumed."""
        self.tracker = None
        self.stall.clear()
        self._history.clear()
        resume = getattr(self.planner, "resume", None)
        if resume is not None:
            resume()

    def _may_hand_back(self, x_world: np.ndarray, q_rad: np.ndarray) -> bool:
        """Whether the tracked plan may stop here (EE at x [m], arm at q [rad]): `arm-aware`
        only, fewer than MAX_HANDBACKS so far, HANDBACK_PROGRESS_M past the stall, the line to
        the goal clear by HANDBACK_LINE_MARGIN_M, every link HANDBACK_ARM_MARGIN_M clear."""
        planner = self.planner
        if planner.name != "arm-aware" or self.pose_goal or self.counters.handbacks >= MAX_HANDBACKS:
            return False
        goal = planner.goal_world
        tracker = self.tracker
        tracked = tracker is not None and tracker.progress() >= self._plan_from + HANDBACK_FRACTION * (
            1.0 - self._plan_from)
        if not tracked and float(np.linalg.norm(goal - x_world)) > self._stalled_goal_m - HANDBACK_PROGRESS_M:
            return False
        line_m = planner.d_min + HANDBACK_LINE_MARGIN_M
        if any(o.segment_clearance_m(x_world, goal) < line_m for o in self.checker.obstacles):
            return False
        return self.checker.margin_m(q_rad, HANDBACK_ARM_MARGIN_M) >= HANDBACK_ARM_MARGIN_M

    def _fallback(self, q_rad: np.ndarray) -> None:
        if self.counters.fallback_count - self.counters.handbacks >= MAX_FALLBACKS:
            self.status = "deadlock"
            return
        self.counters.planning_attempts += 1
        self._sync_obstacles()
        back = self._backoff_indices()
        started, checks, cpu_started = time.perf_counter(), self.checker.counters.checks, time.process_time()
        plan = self._plan(q_rad, [self._history[i] for i in back])
        vertices = plan.vertices_rad if plan.vertices_rad is not None else plan.path_rad
        ends = [q_rad] if vertices is None else [q_rad, vertices[0], vertices[-1]]
        if plan.path_rad is not None and plan.start_index > 0:     # the recorded path back to the plan's start
            self._prepend_retrace(plan, back[plan.start_index - 1])
        path = self._shorten(plan, ends) if plan.path_rad is not None else None
        self.counters.planning_time_s += time.perf_counter() - started
        self.counters.planning_cpu_time_s += time.process_time() - cpu_started
        self.counters.planning_checks += self.checker.counters.checks - checks     # goals and smoothing too
        self.counters.planning_capped = self.counters.planning_capped or plan.capped
        if plan.path_rad is None or path is None:
            self._failures += 1
            self.stall.clear()
            if self._failures >= MAX_PLAN_FAILURES or self.planner.name == "rrt-connect":
                self.status = "no_path"
            return
        self._adopt(path)

    def _adopt(self, path: np.ndarray) -> None:
        """Track the dense joint path (k, n) [rad]: its time law, then the tracker (a plan that a
        moving obstacle already invalidates is dropped at once)."""
        self.counters.fallback_count += 1
        self._rechoices_in_row = 0
        self._plan_from = 0.0
        started = time.perf_counter()
        try:
            timed = self._time(path)
        except RuntimeError:                      # TOPP-RA found no time law: the reactive layer goes on
            self.counters.fallback_count -= 1
            self.stall.clear()
            return
        finally:
            self.counters.time_law_time_s += time.perf_counter() - started
        self.tracker = PlanTracker(timed, self.dt_s, self.time_s, path)
        self._watch.restart()
        if not self._plan_clear():
            self._drop_plan()

    def _look_at_start(self, x_world: np.ndarray, q_rad: np.ndarray, goal_m: float) -> None:
        """At the trial's first step (`arm-aware`): when no EE line (straight or through one via
        point, `_task_plan`) holds from the start configuration q [rad], the reactive layer is
        likely to wedge the arm; a joint plan from q (`_start_plan`) whose EE path is at most
        START_PLAN_MAX_RATIO times the straight line to the goal (EE at x [m], goal_m away) is
        then tracked at once. Its work is counted as planning; only an adopted plan as an attempt.
        Not in a scene with moving obstacles (there the reactive layer is what dodges them)."""
        world = self._world() or self.checker.obstacles
        if any(o.moving for o in [*world, *self.checker.obstacles]):
            return
        self._sync_obstacles()
        started, checks, cpu_started = time.perf_counter(), self.checker.counters.checks, time.process_time()
        plan = None if self._task_plan(q_rad) is not None else self._start_plan(q_rad)
        path = None
        if plan is not None and plan.vertices_rad is not None and (
                ee_length_m(plan.vertices_rad, self._ee_position) <= START_PLAN_SMOOTH_RATIO * goal_m):
            path = self._shorten(plan, [q_rad, self.q_target_rad])
            ratio = ee_length_m(plan.vertices_rad, self._ee_position) / max(goal_m, 1e-9)
            if ratio > START_PLAN_MAX_RATIO:
                path = None
        self.counters.planning_time_s += time.perf_counter() - started
        self.counters.planning_cpu_time_s += time.process_time() - cpu_started
        self.counters.planning_checks += self.checker.counters.checks - checks
        if plan is not None and plan.capped:
            self.counters.planning_capped = True
        if path is None:
            return
        self.counters.planning_attempts += 1
        self.counters.planned_at_start = True
        self._stalled_goal_m = goal_m
        self._adopt(path)

    def _start_plan(self, q_rad: np.ndarray) -> JointPlan | None:
        """The straight joint segment from q [rad] to the clear target configuration, when every
        state of it is valid (checked at the planner's resolution); else None (no search: a plan
        that needs one is left to the fallback, where the reactive layer stalls)."""
        checker = self.checker
        checker.relax_for(q_rad)
        valid = relaxed_validity(checker, [q_rad, self.q_target_rad])
        first = checker.counters.checks
        if not motion_valid(q_rad, self.q_target_rad, valid, self._resolution_rad()):
            return None
        vertices = np.array([q_rad, self.q_target_rad])
        return JointPlan(densify(vertices), 0.0, 0, checker.counters.checks - first, vertices_rad=vertices)

    def _resolution_rad(self) -> float:
        """The planner's motion-check resolution [rad]: STATE_RESOLUTION of the joint box's diagonal."""
        spec = self.checker.sim.spec
        return STATE_RESOLUTION * float(np.linalg.norm(spec.joint_upper_rad - spec.joint_lower_rad))

    def _direct_plan(self, q_rad: np.ndarray) -> JointPlan | None:
        """From the stall at q [rad]: the straight joint segment to the clear target configuration
        from q, from a backoff configuration or from the oldest recorded one (after retracing the
        recorded path back to it, knots every RETRACE_KNOT_S), the cheapest for the EE first --
        the estimate is the retrace's EE length plus the segment's (chords, DIRECT_EE_SAMPLES) --
        and the first whose states are all valid is the plan; None after DIRECT_STAGE_CHECKS checks
        or when none is."""
        checker, history = self.checker, self._history
        last = len(history) - 1
        every = max(1, int(round(RETRACE_KNOT_S / self.dt_s)))
        candidates = []
        for stop in sorted({last, *self._backoff_indices(), 0}, reverse=True):
            knots = [history[i] for i in range(last, stop, -every)] + [history[stop]]
            cost = (_chord_length_m(np.array(knots), self._ee_position)
                    + _chord_length_m(np.linspace(history[stop], self.q_target_rad, DIRECT_EE_SAMPLES),
                                      self._ee_position))
            candidates.append((cost, stop, knots))
        checker.relax_for(q_rad)
        first, resolution = checker.counters.checks, self._resolution_rad()
        for _, stop, knots in sorted(candidates, key=lambda c: c[0]):
            if checker.counters.checks - first >= DIRECT_STAGE_CHECKS:
                break
            q_from = history[stop]
            valid = relaxed_validity(checker, [q_rad, q_from, self.q_target_rad])
            if valid(q_from) and motion_valid(q_from, self.q_target_rad, valid, resolution):
                vertices = np.array([*knots[:-1], q_from, self.q_target_rad])
                return JointPlan(densify(vertices), 0.0, 0, checker.counters.checks - first, vertices_rad=vertices)
        return None

    def _prepend_retrace(self, plan: JointPlan, stop: int) -> None:
        """A plan from the backoff configuration at history index `stop` starts from where the arm
        is: the recorded joint path back to it (knots every RETRACE_KNOT_S) before its vertices,
        so that shortening may cut across the turn."""
        vertices = plan.vertices_rad if plan.vertices_rad is not None else plan.path_rad
        assert vertices is not None
        retrace = [self._history[i] for i in range(len(self._history) - 1, stop, -1)]
        every = max(1, int(round(RETRACE_KNOT_S / self.dt_s)))
        knots = retrace[::every]
        plan.vertices_rad = np.vstack([np.array(knots), vertices])
        plan.start_index = 0

    def _shorten(self, plan: JointPlan, ends: Sequence[np.ndarray]) -> np.ndarray:
        """The plan's vertices shortened for the EE's path (`ee_shortcut`, then random shortcuts;
        plan.vertices_rad updated), then its corners rounded: the dense path (k, n) [rad] the time
        law takes. States within RELAXED_RADIUS_RAD of `ends` [rad] are checked relaxed."""
        vertices = plan.vertices_rad if plan.vertices_rad is not None else plan.path_rad
        assert vertices is not None
        plan.vertices_rad = vertices
        if plan.task_space:
            return densify(vertices)
        valid = relaxed_validity(self.checker, ends)
        spec = self.checker.sim.spec
        resolution = STATE_RESOLUTION * float(np.linalg.norm(spec.joint_upper_rad - spec.joint_lower_rad))
        shortened = ee_shortcut(vertices, valid, self._ee_position, resolution)
        first = self.checker.counters.checks
        rng = np.random.default_rng(self._seed if self._seed is not None else 0)
        plan.vertices_rad = random_ee_shortcut(
            shortened, valid, self._ee_position, resolution, rng, SHORTCUT_ATTEMPTS,
            lambda: self.checker.counters.checks - first >= SHORTCUT_CHECKS)
        first = self.checker.counters.checks
        smoothed = ee_smooth(plan.vertices_rad, valid, self.checker.hulls.ee_point_and_jacobian, resolution,
                             spec.joint_lower_rad + LIMIT_MARGIN_RAD, spec.joint_upper_rad - LIMIT_MARGIN_RAD,
                             lambda: self.checker.counters.checks - first >= EE_SMOOTH_CHECKS, self._self_clear)
        if ee_length_m(smoothed, self._ee_position) < ee_length_m(plan.vertices_rad, self._ee_position):
            plan.vertices_rad = smoothed                 # knots 0.15 rad apart: the time law's spline rounds them
            return densify(smoothed)
        return round_corners(plan.vertices_rad, valid)

    def _self_clear(self, q_rad: np.ndarray) -> bool:
        """Whether the arm at q [rad] keeps its self clearance plus SMOOTH_SELF_MARGIN_M between
        non-adjacent links (PyBullet's meshes in the checker's client): the EE smoothing may fold
        the arm, and the QP's self-clearance rows would hold a plan that does."""
        sim = self.checker.sim
        need = sim.spec.self_clearance_m + SMOOTH_SELF_MARGIN_M
        sim.reset(q_rad)
        return sim.self_clearance_m(need) >= need

    def _time(self, path_rad: np.ndarray) -> TimedPlan:
        """TOPP-RA's time law of the dense path (k, n) [rad] within the joint speed and
        acceleration (ACCEL_TIME_S) limits and the planner's EE speed cap."""
        limits = self.checker.sim.spec.joint_speed_limit_rad_s
        return time_plan(path_rad, limits, limits / ACCEL_TIME_S, self._ee_position, self.ee_speed_cap_m_s)

    def _plan(self, q_rad: np.ndarray, backoff_rad: list[np.ndarray]) -> JointPlan:
        """One planning attempt in up to five stages, within the attempt's time cap in all:
        -. (`arm-aware` only) the EE from where it is straight to the goal, or through one via
           point beside the line (`_task_plan`), in TASK_STAGE_CHECKS checks; then one straight
           joint motion to the clear target configuration (`_direct_plan`), in DIRECT_STAGE_CHECKS;
        0. from q [rad] alone (no retrace) to the target's clear IK solution seeded from q (the
           arm's own branch, near in joint space), in OWN_STAGE_CHECKS checks;
        1. from q or the backoff configurations to the clear target configuration, in
           FIRST_STAGE_CHECKS checks;
        2. -- that branch may not connect -- to it or further IK solutions of the target
           (seeded from the arm's own configurations and from random ones)."""
        started = time.perf_counter()
        task = self._task_plan(q_rad) if self.planner.name == "arm-aware" else None
        if task is not None:                             # the EE straight, or through one via point
            return task
        direct = self._direct_plan(q_rad) if self.planner.name == "arm-aware" else None
        if direct is not None:                           # one straight joint motion, maybe after a retrace
            return direct
        seed = None if self._seed is None else self._seed + self.counters.planning_attempts
        own = None if self.pose_goal else self._own_goal(q_rad)   # the target on the arm's own IK branch
        plan = plan_joint_path(self.checker, q_rad, self.q_target_rad, self.time_cap_s, seed=seed, backoff_rad=(),
                               check_budget=OWN_STAGE_CHECKS, goals_rad=[] if own is None else [own])
        if plan.path_rad is not None:                    # from the wedge itself: no retrace
            return plan
        checks = plan.checks
        plan = plan_joint_path(self.checker, q_rad, self.q_target_rad, self._left_s(started), seed=seed,
                               backoff_rad=backoff_rad, check_budget=FIRST_STAGE_CHECKS)
        plan.checks += checks
        if plan.path_rad is not None:
            return plan
        capped = plan.capped
        if self.pose_goal:                               # no other goal has the target's orientation
            return plan
        branch = []
        for g in [q_rad, *backoff_rad][:GOAL_SEEDS]:
            if self._left_s(started) <= 0.0:
                capped = True                            # the wall-time cap cut the goal set short
                break
            found = self._goal_near(g, [self.q_target_rad])
            if found is not None:
                branch.append(found)
        pool, pool_capped = self._random_goal_pool(started)
        second = plan_joint_path(self.checker, q_rad, self.q_target_rad, self._left_s(started), seed=seed,
                                 backoff_rad=backoff_rad, goals_rad=branch + pool)
        second.checks += plan.checks
        second.capped = second.capped or capped or pool_capped
        return second

    def _task_plan(self, q_rad: np.ndarray) -> JointPlan | None:
        """The EE from where it is straight to the goal, or through one via point (shortest first,
        supervisors/ee_line.py), within TASK_STAGE_CHECKS checks; None when no candidate holds."""
        checker, started = self.checker, time.perf_counter()
        first = checker.counters.checks
        checker.relax_for(q_rad)
        valid = relaxed_validity(checker, [q_rad, self.q_target_rad])
        spec = checker.sim.spec
        lower, upper = spec.joint_lower_rad, spec.joint_upper_rad
        resolution = STATE_RESOLUTION * float(np.linalg.norm(upper - lower))
        hulls = checker.hulls
        for polyline in iter_candidate_polylines(self._ee_position(q_rad), self.planner.goal_world,
                                                 checker.obstacles, checker.d_min_m):
            if checker.counters.checks - first >= TASK_STAGE_CHECKS:
                break
            path = follow_polyline(q_rad, polyline, self.q_target_rad, valid, hulls.ee_point_and_jacobian,
                                   resolution, lower, upper)
            if path is not None:
                return JointPlan(densify(path), time.perf_counter() - started, 0, checker.counters.checks - first,
                                 vertices_rad=path, task_space=True)
        return None

    def _left_s(self, started_s: float) -> float:
        """What is left [s] of the attempt's time cap, started at perf_counter() = started_s [s]."""
        return self.time_cap_s - (time.perf_counter() - started_s)

    def _random_goal_pool(self, started_s: float) -> tuple[list[np.ndarray], bool]:
        """Up to RANDOM_GOALS clear IK solutions [rad] of the target from random seeds (once per
        trial), and whether the attempt's wall-time cap (started at perf_counter() = started_s)
        cut the search short (then it is searched again next attempt)."""
        if self._random_goals is None:
            pool: list[np.ndarray] = []
            for _ in range(RANDOM_GOAL_TRIES):
                if len(pool) >= RANDOM_GOALS:
                    break
                if self._left_s(started_s) <= 0.0:
                    return pool, True
                q = self._goal_near(self._goal_rng.uniform(self.checker.sim.spec.joint_lower_rad,
                                                                 self.checker.sim.spec.joint_upper_rad),
                                    [self.q_target_rad, *pool])
                if q is not None:
                    pool.append(q)
            self._random_goals = pool
        return list(self._random_goals), False

    def _own_goal(self, q_rad: np.ndarray) -> np.ndarray | None:
        """The target's position IK [rad] seeded from q [rad] (the arm's own branch: a short
        joint path), if the checker accepts it; no clearance raising (it is cheap)."""
        q = position_ik_near(self.checker.sim, self.planner.goal_world, q_rad)
        if q is None or not self.checker.valid(q) or float(np.max(np.abs(q - self.q_target_rad))) < GOAL_DISTINCT_RAD:
            return None
        return q

    def _goal_near(self, q_seed_rad: np.ndarray, held: list[np.ndarray]) -> np.ndarray | None:
        """The target's clear IK solution [rad] seeded from q_seed [rad], if valid and not within
        GOAL_DISTINCT_RAD of one `held`; else None."""
        checker = self.checker
        q = clear_ik_near(checker.sim, self.planner.goal_world, q_seed_rad,
                          checker.arm_clearance_m + GOAL_EXTRA_CLEARANCE_M)
        if q is None or not checker.valid(q) or min((float(np.max(np.abs(q - g))) for g in held),
                                                    default=math.inf) < GOAL_DISTINCT_RAD:
            return None
        return q

    def _sync_obstacles(self) -> None:
        """Check against the obstacles where the planner last saw them (moving scenes)."""
        seen = getattr(self.planner, "seen_obstacles", None)
        if seen is not None:
            self.checker.sync(seen)

    def _backoff_indices(self) -> list[int]:
        """History indices of the configurations BACKOFF_S [s] ago (those the history holds)."""
        last = len(self._history) - 1
        steps = [int(round(b / self.dt_s)) for b in BACKOFF_S]
        return [last - k for k in steps if k <= last]

    def _rechoose(self, x_world: np.ndarray, q_rad: np.ndarray) -> bool:
        """Steer the arm-aware planner along the best-scored tangent; False when it is not
        following a boundary or has re-chosen MAX_RECHOICES times since the last fallback."""
        steer = getattr(self.planner, "steer", None)
        following = getattr(self.planner, "mode", None) == Mode.FOLLOW_BOUNDARY
        if steer is None or not following or self._rechoices_in_row >= MAX_RECHOICES:
            return False
        self._sync_obstacles()
        obstacle = self.checker.obstacles[int(getattr(self.planner, "followed", 0) or 0)]
        _, normal = obstacle.distance_and_normal(x_world)
        best = self._best_direction(x_world, q_rad, normal)
        if best is None or not steer(best, normal, x_world):
            return False
        self._rechoices_in_row += 1
        self.counters.rechoices += 1
        self.stall.clear()
        return True

    def _best_direction(self, x_world: np.ndarray, q_rad: np.ndarray, normal: np.ndarray) -> np.ndarray | None:
        """The candidate tangent (3,) with the best predicted clearance + progress score."""
        helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
        u = np.cross(normal, helper)
        u /= np.linalg.norm(u)
        w = np.cross(normal, u)
        to_goal = self.planner.goal_world - x_world
        to_goal /= max(float(np.linalg.norm(to_goal)), 1e-12)
        best, best_score = None, -math.inf
        for k in range(CANDIDATE_DIRECTIONS):
            angle = 2.0 * math.pi * k / CANDIDATE_DIRECTIONS
            direction = math.cos(angle) * u + math.sin(angle) * w
            score = self._predicted_margin_m(q_rad, direction) + PROGRESS_WEIGHT * float(direction @ to_goal)
            if score > best_score:
                best, best_score = direction, score
        return best

    def _predicted_margin_m(self, q_rad: np.ndarray, direction: np.ndarray) -> float:
        """Link clearance less its requirement [m] after moving the EE PREDICT_STEP_M along `direction`."""
        sim = self.checker.sim
        sim.reset(q_rad)
        jac = sim.ee_jacobian_world()                                   # (3, 7)
        step = jac.T @ np.linalg.solve(jac @ jac.T + PREDICT_DAMPING_M ** 2 * np.eye(3), PREDICT_STEP_M * direction)
        q_next = np.clip(q_rad + step, sim.spec.joint_lower_rad, sim.spec.joint_upper_rad)
        return self.checker.margin_m(q_next, PREDICT_WITHIN_M)

    def metrics(self) -> dict[str, float | int]:
        """result.json's supervisor metrics: fallback_count, fallback_time [s], planning_time [s]
        (wall time, summed), planning_attempts, rechoices, handbacks, replans, planning_capped,
        planning_checks, time_law_time [s], planning_cpu_time [s] (process CPU time, summed),
        planned_at_start (the look at the start adopted a plan)."""
        c = self.counters
        return {"fallback_count": c.fallback_count, "fallback_time": c.fallback_time_s,
                "planning_time": c.planning_time_s, "planning_attempts": c.planning_attempts,
                "rechoices": c.rechoices, "handbacks": c.handbacks, "replans": c.replans,
                "planning_capped": c.planning_capped, "planning_checks": c.planning_checks,
                "time_law_time": c.time_law_time_s, "planning_cpu_time": c.planning_cpu_time_s,
                "planned_at_start": c.planned_at_start}

    def close(self) -> None:
        """Release the checker's PyBullet client."""
        self.checker.close()
