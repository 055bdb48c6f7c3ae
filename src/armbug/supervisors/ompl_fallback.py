"""The global fallback: a joint-space plan with OMPL (RRT-Connect, then path simplification).

`plan_joint_path(checker, q_from, q_to, time_cap_s, ...)` asks OMPL for a path in the iiwa's
joint box -- from q_from or further start configurations, to q_to or further goal
configurations -- whose every state and motion (checked at STATE_RESOLUTION of the space's
extent) `checker.valid` accepts, within PLAN_CHECK_BUDGET validity checks (and SIMPLIFY_CHECK_BUDGET
more for simplification), and at most `time_cap_s` of wall time in all; the path comes back
densely interpolated (no joint moving more than WAYPOINT_STEP_RAD between
waypoints). OMPL 2.x (pip `ompl`, nanobind bindings; the `plan` extra) is imported here only.
OMPL's process-wide seed is set from the trial's generator before each attempt and planning
ends on a budget of validity checks (the wall-time cap only as a safety net), so the same seed
gives the same plan unless the cap binds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.iiwa import IIWA14
from ..core.robot_spec import RobotSpec
from .clearance import ArmClearanceChecker

STATE_RESOLUTION = 0.004
"""Motions are checked every this fraction of the joint box's diagonal (~0.06 rad; it was 0.002,
twice the checks). Between checked states a link may dip a few mm below the plan's inflated
clearance; the plan is the reference of the QP, whose clearance rows keep every link clear."""
PLAN_CHECK_BUDGET = 40000
"""Validity checks one RRT-Connect attempt may make (~2-4 s on a shared core): the termination
that repeats with the seed (the wall-time cap is only a safety net)."""
SIMPLIFY_CHECK_BUDGET = 400
"""Validity checks the path simplification (shortcutting, vertex reduction) may make."""
OMPL_SEED_MODULUS = 2 ** 31 - 2
"""OMPL seeds are positive 32-bit integers: the trial's seed is taken modulo this, plus one."""
WAYPOINT_STEP_RAD = 0.01
"""The returned path moves no joint more than this [rad] between waypoints."""
RELAXED_RADIUS_RAD = 0.2
"""States within this [rad] (every joint) of the start or goal are checked relaxed
(ArmClearanceChecker.valid(relaxed=True)): the arm may leave a wedged configuration."""
LIMIT_MARGIN_RAD = 0.02
"""Plans keep this far inside the joint position limits [rad] (the QP's dampers act near them)."""


@dataclass
class JointPlan:
    """A planning attempt: the path (k, 7) [rad] or None, the wall time it took [s], the index
    of the start it leaves from, and how many validity checks it made."""

    path_rad: np.ndarray | None
    planning_time_s: float
    start_index: int = 0
    checks: int = 0
    capped: bool = False
    """The wall-time safety cap, not the check budget, ended planning or simplification."""
    vertices_rad: np.ndarray | None = None
    """The simplified path's vertices (m, 7) [rad] (path_rad is them densified)."""
    task_space: bool = False
    """The path moves the EE along a straight line or a via point (supervisors/ee_line.py): not
    shortened or rounded further."""


def _ompl() -> tuple[object, object, object]:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
    ou.setLogLevel(ou.LOG_NONE)
    return ob, og, ou


def densify(states: np.ndarray) -> np.ndarray:
    """Waypoints (k, 7) with no joint moving more than WAYPOINT_STEP_RAD between neighbours."""
    out = [states[0]]
    for a, b in zip(states[:-1], states[1:]):
        steps = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / WAYPOINT_STEP_RAD)))
        out.extend(a + (b - a) * (k / steps) for k in range(1, steps + 1))
    return np.array(out)


def _bounds(ob: object, ends: list[np.ndarray], spec: RobotSpec) -> object:
    """The joint box less LIMIT_MARGIN_RAD, widened to hold every start and the goal (the QP may end nearer)."""
    n = spec.num_joints
    bounds = ob.RealVectorBounds(n)  # type: ignore[attr-defined]
    for j in range(n):
        values = [float(q[j]) for q in ends]
        bounds.setLow(j, min(float(spec.joint_lower_rad[j]) + LIMIT_MARGIN_RAD, *values))
        bounds.setHigh(j, max(float(spec.joint_upper_rad[j]) - LIMIT_MARGIN_RAD, *values))
    return bounds


class _Budget:
    """The planning termination: `checks` validity checks, or `cap_s` [s] of wall time (a safety
    net: with the check budget binding, the same seed gives the same plan)."""

    def __init__(self, checks: int, cap_s: float) -> None:
        self.checks, self.used = checks, 0
        self.deadline_s = time.perf_counter() + cap_s

        self.capped = False

    def spent(self) -> bool:
        """Whether planning must stop (`capped` set when the wall-time cap, not the budget, says so)."""
        if self.used >= self.checks:
            return True
        if time.perf_counter() >= self.deadline_s:
            self.capped = True
            return True
        return False


def _checker_spec(checker: ArmClearanceChecker) -> RobotSpec:
    """The arm the checker checks (its simulation's spec; the iiwa for a checker without one)."""
    sim = getattr(checker, "sim", None)
    return sim.spec if sim is not None else IIWA14


def _validity(checker: ArmClearanceChecker, budget: _Budget, ends: list[np.ndarray]) -> Callable[[object], bool]:
    """OMPL's validity callable: `checker.valid`, relaxed within RELAXED_RADIUS_RAD of any end."""
    n = _checker_spec(checker).num_joints
    buffer = np.zeros(n)
    stacked = np.array(ends)                                   # (m, n)

    def is_valid(state: object) -> bool:
        budget.used += 1
        for j in range(n):
            buffer[j] = state[j]  # type: ignore[index]
        near_end = float(np.min(np.max(np.abs(stacked - buffer), axis=1))) < RELAXED_RADIUS_RAD
        return checker.valid(buffer, relaxed=near_end)
    return is_valid


class RelaxedValidity:
    """The planner's validity of a configuration q [rad] (n,) outside OMPL (smoothing a plan):
    `checker.valid`, relaxed within RELAXED_RADIUS_RAD of any of the plan's `ends`. Called on
    one configuration, or `first_invalid` on a motion's states (k, n) in one batch."""

    def __init__(self, checker: ArmClearanceChecker, ends: Sequence[np.ndarray]) -> None:
        self.checker = checker
        self._ends = np.array(ends)                            # (m, n)

    def __call__(self, q_rad: np.ndarray) -> bool:
        near_end = float(np.min(np.max(np.abs(self._ends - q_rad), axis=1))) < RELAXED_RADIUS_RAD
        return self.checker.valid(q_rad, relaxed=near_end)

    def first_invalid(self, states_rad: np.ndarray) -> int:
        """The index of the first of the states (k, n) [rad] that is not valid, k when all are
        (the same answers and check counts as calling this on each in turn until one fails)."""
        states = np.asarray(states_rad, dtype=float)
        if len(states) == 0:
            return 0
        near_end = np.min(np.max(np.abs(states[:, None, :] - self._ends[None]), axis=2), axis=1) < RELAXED_RADIUS_RAD
        return self.checker.first_invalid(states, near_end)


def relaxed_validity(checker: ArmClearanceChecker, ends: Sequence[np.ndarray]) -> RelaxedValidity:
    """`RelaxedValidity(checker, ends)`: `checker.valid`, relaxed within RELAXED_RADIUS_RAD of
    any of the plan's `ends` [rad]."""
    return RelaxedValidity(checker, ends)


def plan_joint_path(checker: ArmClearanceChecker, q_from_rad: np.ndarray, q_to_rad: np.ndarray,
                    time_cap_s: float, seed: int | None = None, backoff_rad: Sequence[np.ndarray] = (),
                    check_budget: int = PLAN_CHECK_BUDGET, goals_rad: Sequence[np.ndarray] = ()) -> JointPlan:
    """RRT-Connect to q_to [rad] (7,) from q_from or any of the `backoff_rad` configurations
    (earlier ones the arm passed: one tree from all of them), through `checker`-valid
    configurations, then shortcutting; at most `check_budget` validity checks for planning and
    SIMPLIFY_CHECK_BUDGET for shortcutting, and `time_cap_s` [s] of wall time in all. `seed`
    seeds OMPL's generators. JointPlan(None, ...) when none is found; `start_index` names the
    start the path leaves from (0: q_from, k: backoff_rad[k - 1]). `goals_rad`: further goal
    configurations (other IK solutions of the same target) the path may end at instead."""
    ob, og, ou = _ompl()
    started = time.perf_counter()
    if seed is not None:
        ou.RNG.setSeed(int(seed) % OMPL_SEED_MODULUS + 1)  # type: ignore[attr-defined]
    checker.relax_for(q_from_rad)
    starts = [np.asarray(q_from_rad, dtype=float)] + [np.asarray(q, dtype=float) for q in backoff_rad]
    spec = _checker_spec(checker)
    n = spec.num_joints
    space = ob.RealVectorStateSpace(n)  # type: ignore[attr-defined]
    ends = [*starts, np.asarray(q_to_rad, dtype=float), *[np.asarray(q, dtype=float) for q in goals_rad]]
    space.setBounds(_bounds(ob, ends, spec))
    setup = og.SimpleSetup(space)  # type: ignore[attr-defined]
    budget = _Budget(check_budget, time_cap_s)
    setup.setStateValidityChecker(_validity(checker, budget, ends))
    info = setup.getSpaceInformation()
    goal = ob.GoalStates(info)  # type: ignore[attr-defined]
    for k, q in enumerate(ends):
        state = space.allocState()
        for j in range(n):
            state[j] = float(q[j])
        if k < len(starts):
            setup.addStartState(state)
        else:
            goal.addState(state)
    setup.setGoal(goal)
    info.setStateValidityCheckingResolution(STATE_RESOLUTION)
    setup.setPlanner(og.RRTConnect(info))  # type: ignore[attr-defined]
    solved = setup.solve(ob.PlannerTerminationCondition(budget.spent))  # type: ignore[attr-defined]
    if not (bool(solved) and setup.haveExactSolutionPath()):
        return JointPlan(None, time.perf_counter() - started, checks=budget.used, capped=budget.capped)
    path = setup.getSolutionPath()
    budget.checks = budget.used + SIMPLIFY_CHECK_BUDGET
    setup.getPathSimplifier().simplify(path, ob.PlannerTerminationCondition(budget.spent))  # type: ignore[attr-defined]
    states = np.array([[path.getState(i)[j] for j in range(n)] for i in range(path.getStateCount())])
    first = int(np.argmin([float(np.max(np.abs(states[0] - q))) for q in starts]))
    return JointPlan(densify(states), time.perf_counter() - started, first, budget.used, budget.capped, states)
