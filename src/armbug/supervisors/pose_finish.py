"""Finishing a pose target: a joint-space move to its clear goal configuration when the reactive
layer has brought the EE near the target but cannot turn it there.

The reactive planners steer the EE position; the QP's orientation task (secondary to clearance and
to the position task) turns the EE as far as the arm's branch of the IK allows. On the wrong branch
it cannot: the EE waits at the target position 3-100 deg off. `PoseFinish` watches each reactive
step. With the EE within d_min of the target (the planner's own clearance scale), when for
STALL_WINDOW_S neither the goal distance improved by POSITION_PROGRESS_M nor the orientation error
by ORIENTATION_PROGRESS_FRACTION of itself (a turn that creeps is a stalled one), it plans from the
arm's q to a clear pose goal configuration (robots/pose_ik.py: the trial's, or the one the pose IK
reaches from q alone when that is nearer in joint space) -- the straight joint segment when every
state of it is valid, else OMPL RRT-Connect (supervisors/ompl_fallback.py) within PLAN_CHECKS
validity checks -- shortens it for the EE and rounds its corners (supervisors/smoothing.py), times
it with TOPP-RA (supervisors/time_law.py) and tracks it as the joint-velocity reference of the
trial's QP (supervisors/plan_tracking.py), whose clearance and self-clearance rows still bind:
orientation never wins over clearance. States are checked on the link meshes at the arm clearance
(`ArmClearanceChecker`) and, as the QP keeps them, on its capsules and its self pairs
(`PoseFinishChecker`: a plan the QP's rows would hold back is no plan). A plan is
dropped, and the reactive layer resumes, when its clock has not advanced for TRACK_STALL_S (a row
holds the arm) or a moving obstacle will cross it (supervisors/plan_watch.py). At most
MAX_ATTEMPTS planning attempts per trial. OMPL is seeded from the trial's generator.
Position-only trials have no PoseFinish.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.obstacles import Obstacle
from ..core.robot_spec import RobotSpec
from .clearance import RELAXED_EXTRA_M, ArmClearanceChecker
from .ompl_fallback import STATE_RESOLUTION, JointPlan, plan_joint_path, relaxed_validity
from .plan_tracking import PlanTracker, PlanValidity
from .plan_watch import WATCH_HORIZON_S, WatchClock
from .smoothing import ee_shortcut, motion_valid, round_corners
from .time_law import time_plan

STALL_WINDOW_S = 1.0
"""With the EE within d_min of the target position, the finish plans once for this long [s] ..."""
POSITION_PROGRESS_M = 0.002
"""... the best goal distance has not improved by this [m] ..."""
ORIENTATION_PROGRESS_FRACTION = 0.2
"""... nor the best orientation error by this fraction of itself (the QP's unhindered turn, gain
3 /s, takes ~95 % of it off in a second; a turn a clearance row or a joint limit holds creeps:
Panda hidden draw 7100 lost 0.5 -> 0.1 deg/s at 83 deg off, and the deadlock rule ended it) ..."""
ORIENTATION_PROGRESS_DEG = 0.5
"""... and at least by this [deg]."""
PLAN_CHECKS = 10000
"""Validity checks one RRT-Connect attempt may make (the straight segment's come first)."""
PLANNING_TIME_CAP_S = 120.0
"""Wall time [s] one attempt may take: a safety net only, the check budget ends it."""
MAX_ATTEMPTS = 2
"""Planning attempts per trial (a failed one, or a plan dropped, lets the reactive layer go on)."""
TRACK_STALL_S = 2.0
"""A plan whose clock has not advanced for this long [s] (the QP holds the arm back) is dropped."""
ACCEL_TIME_S = 0.25
"""The time law's joint acceleration limit: each joint's speed limit reached in this [s] (as the
arm-aware supervisor's)."""
COMMAND_SPEED_FRACTION = 0.95
"""A tracked plan's command keeps the EE within this fraction of the planner's speed cap."""
SEED_BOUND = 2 ** 31
"""OMPL's seed is drawn from [0, SEED_BOUND) by the trial's generator."""

NearGoal = Callable[[np.ndarray], "np.ndarray | None"]
"""q [rad] (n,) -> a clear pose goal configuration [rad] reached from q alone, or None."""


class PoseFinishChecker(ArmClearanceChecker):
    """`ArmClearanceChecker` whose valid states also keep what the trial's QP keeps beside the mesh
    clearances: with `capsules`, the clearances on its conservative capsules (robots.link_capsules);
    with `self_clearance_m` [m], the self clearance of its self rows' link pairs (RobotSpec.self_row_pairs,
    PyBullet's meshes) -- each at the same inflation or relaxed depth as the meshes. A plan the QP's
    rows would hold back is no plan (a straight joint move of the Panda passed 5 mm between two links
    whose rows keep 1 cm, and its clock stopped there)."""

    def __init__(self, obstacles: Sequence[Obstacle], d_min_m: float, arm_clearance_m: float,
                 ee_link_clearance_m: float, spec: RobotSpec | None = None, capsules: bool = False,
                 self_clearance_m: float | None = None) -> None:
        super().__init__(obstacles, d_min_m, arm_clearance_m, ee_link_clearance_m, spec=spec)
        self.capsules, self.self_clearance_m = capsules, self_clearance_m
        self.extra_shift_m = self.relaxed_shift_m

    def _extra_margin_m(self, q_rad: np.ndarray) -> float:
        """The smallest capsule clearance and self clearance less their requirements [m] at q (1 m
        when none is near or checked)."""
        self.sim.reset(q_rad)
        margin = 1.0
        if self.capsules:
            within = max(self.arm_clearance_m, self.ee_link_clearance_m) + self.inflation_m
            mask = self.sim.spec.ee_body_mask
            for r in self.sim.capsule_proximity_rows(within):
                if r[0] >= 0:
                    margin = min(margin, r[2] - (self.ee_link_clearance_m if mask[int(r[0])] else self.arm_clearance_m))
        if self.self_clearance_m is not None:
            for r in self.sim.self_rows_for_qp(self.self_clearance_m + self.inflation_m):
                margin = min(margin, r[2] - self.self_clearance_m)
        return margin

    def relax_for(self, q_rad: np.ndarray) -> None:
        """The relaxed zone deep enough for q [rad] on the meshes, the capsules and the self pairs."""
        super().relax_for(q_rad)
        self.extra_shift_m = min(self.relaxed_shift_m, self._extra_margin_m(q_rad) - RELAXED_EXTRA_M)

    def valid(self, q_rad: np.ndarray, relaxed: bool = False) -> bool:
        """The meshes' validity, then the capsules' and the self pairs' (shifted as the meshes')."""
        if not super().valid(q_rad, relaxed):
            return False
        if not self.capsules and self.self_clearance_m is None:
            return True
        return self._extra_margin_m(q_rad) >= (self.extra_shift_m if relaxed else self.inflation_m)


@dataclass
class PoseFinishCounters:
    """What the finish did: planning attempts, plans tracked, plans dropped, validity checks,
    planning CPU time [s]."""

    attempts: int = 0
    plans: int = 0
    dropped: int = 0
    checks: int = 0
    cpu_time_s: float = 0.0


class PoseFinish:
    """See the module docstring. `checker` at the trial's clearances; q_goal [rad] the clear pose
    goal configuration; target [m]; dt [s]; ee_speed_cap [m/s]; `seed_rng` seeds OMPL."""

    def __init__(self, checker: ArmClearanceChecker, q_goal_rad: np.ndarray, target_world: np.ndarray, dt_s: float,
                 ee_speed_cap_m_s: float, seed_rng: np.random.Generator, near_goal: NearGoal | None = None) -> None:
        self.checker = checker
        self.q_goal_rad = np.array(q_goal_rad, dtype=float)
        self.near_goal = near_goal
        """q [rad] -> a clear pose goal on the arm's own branch (pose IK seeded from q alone), or None."""
        self.target_world = np.asarray(target_world, dtype=float)
        self.near_m = checker.d_min_m
        """The finish is considered with the EE within this [m] of the target: d_min."""
        self.dt_s, self.ee_speed_cap_m_s = dt_s, ee_speed_cap_m_s
        self._seed = int(seed_rng.integers(SEED_BOUND))
        self.tracker: PlanTracker | None = None
        self.status: str | None = None
        """Never set: a finish that fails leaves the trial to the reactive layer's stopping rules."""
        self.counters = PoseFinishCounters()
        self.time_s = 0.0
        self._validity = PlanValidity(checker)
        self._watch = WatchClock(dt_s)
        self._window_steps = max(1, int(math.ceil(STALL_WINDOW_S / dt_s)))
        self._track_stall_steps = max(1, int(math.ceil(TRACK_STALL_S / dt_s)))
        self._last_step_s = -math.inf
        self._clear_window()
        self._tau_s, self._tau_still = 0.0, 0
        self._world: Sequence[Obstacle] = ()

    def _clear_window(self) -> None:
        self._best_goal_m = math.inf
        self._best_error_deg = math.inf
        self._since_best = 0

    def observe(self, obstacles: Sequence[Obstacle]) -> None:
        """This step's world model (the obstacles as sensed now)."""
        self._world = obstacles

    def update(self, x_world: np.ndarray, q_rad: np.ndarray, orientation_error_deg: float) -> np.ndarray | None:
        """Once per control step the reactive layer (or a tracked plan of this finish) would act:
        the plan's joint-velocity reference [rad/s] when the finish drives the arm, else None.
        EE at x [m], arm at q [rad], the EE's orientation error [deg]. A step skipped (another
        supervisor drove the arm) restarts the stall window."""
        self.time_s += self.dt_s
        if self.tracker is not None:
            return self._track(q_rad)
        if self.time_s - self._last_step_s > 1.5 * self.dt_s:
            self._clear_window()
        self._last_step_s = self.time_s
        goal_m = float(np.linalg.norm(self.target_world - x_world))
        closer = goal_m < self._best_goal_m - POSITION_PROGRESS_M
        turned = not math.isfinite(self._best_error_deg) or orientation_error_deg < self._best_error_deg - max(
            ORIENTATION_PROGRESS_DEG, ORIENTATION_PROGRESS_FRACTION * self._best_error_deg)
        if closer:
            self._best_goal_m = goal_m
        if turned:
            self._best_error_deg = orientation_error_deg
        self._since_best = 0 if closer or turned else self._since_best + 1
        if goal_m > self.near_m:
            self._clear_window()
            return None
        if self._since_best < self._window_steps or self.counters.attempts >= MAX_ATTEMPTS:
            return None
        self._clear_window()
        self._plan(q_rad)
        return self._track(q_rad) if self.tracker is not None else None

    def skip(self) -> None:
        """Another supervisor drove the arm this step (the finish's clock still runs)."""
        self.time_s += self.dt_s

    def _track(self, q_rad: np.ndarray) -> np.ndarray | None:
        tracker = self.tracker
        assert tracker is not None
        if self._watch.due() and not self._plan_clear(tracker):
            self._drop()
            return None
        qd = tracker.reference(q_rad)
        if tracker.tau_s > self._tau_s:
            self._tau_s, self._tau_still = tracker.tau_s, 0
        else:
            self._tau_still += 1
        if tracker.done:
            self.tracker = None
            self._clear_window()
        elif self._tau_still > self._track_stall_steps:
            self._drop()
            return None
        return qd

    def _drop(self) -> None:
        self.counters.dropped += 1
        self.tracker = None
        self._clear_window()

    def _plan_clear(self, tracker: PlanTracker) -> bool:
        """The rest of the plan over the watch horizon clear of the moving obstacles where they
        will be (each `Obstacle.ahead` of now, its prescribed motion or sensed velocity held)."""
        known = list(self._world)
        if not any(o.moving for o in known):
            return True
        now_s = self.time_s
        return self._validity.first_invalid(
            tracker, now_s, lambda t: [o.at_time(o.time_s + t - now_s) if o.moving else o for o in known],
            WATCH_HORIZON_S) is None

    def _plan(self, q_rad: np.ndarray) -> None:
        """One attempt: the straight joint segment to the goal, else RRT-Connect; then shortened,
        rounded, timed and tracked."""
        self.counters.attempts += 1
        checker = self.checker
        if self._world:
            checker.sync(self._world)
        cpu_started, first = time.process_time(), checker.counters.checks
        checker.relax_for(q_rad)
        q_from = np.array(q_rad, dtype=float)
        goals = self._goals(q_from)
        valid = relaxed_validity(checker, [q_from, *goals])
        spec = checker.sim.spec
        resolution = STATE_RESOLUTION * float(np.linalg.norm(spec.joint_upper_rad - spec.joint_lower_rad))
        vertices: np.ndarray | None = None
        for goal in goals:                           # the nearest goal first
            if motion_valid(q_from, goal, valid, resolution):
                vertices = np.array([q_from, goal])
                break
        if vertices is None:
            plan: JointPlan = plan_joint_path(checker, q_from, goals[0], PLANNING_TIME_CAP_S,
                                              seed=self._seed + self.counters.attempts, check_budget=PLAN_CHECKS,
                                              goals_rad=goals[1:])
            if plan.path_rad is not None:
                found = plan.vertices_rad if plan.vertices_rad is not None else plan.path_rad
                vertices = ee_shortcut(found, valid, self._ee_position, resolution)
        path = round_corners(vertices, valid) if vertices is not None else None
        if path is not None:
            try:
                timed = time_plan(path, spec.joint_speed_limit_rad_s, spec.joint_speed_limit_rad_s / ACCEL_TIME_S,
                                  self._ee_position, self.ee_speed_cap_m_s)
            except RuntimeError:                     # TOPP-RA found no time law: the reactive layer goes on
                timed = None
            if timed is not None:
                self.tracker = PlanTracker(timed, self.dt_s, self.time_s, path)
                self._tau_s, self._tau_still = 0.0, 0
                self._watch.restart()
                self.counters.plans += 1
        self.counters.checks += checker.counters.checks - first
        self.counters.cpu_time_s += time.process_time() - cpu_started

    def _goals(self, q_rad: np.ndarray) -> list[np.ndarray]:
        """The pose goal configurations [rad] to plan to, nearest to q [rad] first (largest joint
        motion): the trial's, and the one on the arm's own branch (`near_goal`) when clear."""
        goals = [self.q_goal_rad]
        near = self.near_goal(q_rad) if self.near_goal is not None else None
        if near is not None:
            goals.append(np.asarray(near, dtype=float))
        return sorted(goals, key=lambda g: float(np.max(np.abs(g - q_rad))))

    def _ee_position(self, q_rad: np.ndarray) -> np.ndarray:
        """The EE point [m] (3,) at q [rad] (the checker's hull model: no PyBullet)."""
        hulls = self.checker.hulls
        hulls.place(q_rad)
        return hulls.ee_position_world()

    def limit_command(self, qd_rad_s: np.ndarray, ee_jacobian: np.ndarray) -> np.ndarray:
        """A tracked plan's command (n,) [rad/s] scaled so that the EE (Jacobian (3, n)) keeps
        COMMAND_SPEED_FRACTION of the speed cap [m/s]; unscaled among moving obstacles (a clearance
        row may ask a link to get away at a least speed)."""
        if any(o.moving for o in self._world):
            return qd_rad_s
        speed, cap = float(np.linalg.norm(ee_jacobian @ qd_rad_s)), COMMAND_SPEED_FRACTION * self.ee_speed_cap_m_s
        out: np.ndarray = qd_rad_s * (cap / speed) if speed > cap else qd_rad_s
        return out

    def metrics(self) -> dict[str, int]:
        """result.json's `pose_finish_plans` (plans tracked to the pose goal configuration)."""
        return {"pose_finish_plans": self.counters.plans}

    def close(self) -> None:
        """Release the checker's PyBullet client."""
        self.checker.close()
