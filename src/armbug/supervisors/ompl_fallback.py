"""The global fallback: a joint-space plan with OMPL (RRT-Connect, then path simplification).

`plan_joint_path(checker, q_from, q_to, time_cap_s)` asks OMPL for a path in the iiwa's
joint box whose every state and motion (checked at STATE_RESOLUTION of the space's extent)
`checker.valid` accepts, within `time_cap_s` of wall time including simplification; the path
comes back densely interpolated (no joint moving more than WAYPOINT_STEP_RAD between
waypoints). OMPL 2.x (pip `ompl`, nanobind bindings; the `plan` extra) is imported here only.
OMPL draws from its own process-wide generator: plans are not bit-reproducible run to run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..core import iiwa
from .clearance import ArmClearanceChecker

STATE_RESOLUTION = 0.002
"""Motions are checked every this fraction of the joint box's diagonal (~0.03 rad)."""
SIMPLIFY_SHARE = 0.5
"""Of the time left after a solution is found, at most this share goes to simplification."""
SIMPLIFY_MAX_S = 0.3
"""... and at most this long [s] (wall time)."""
WAYPOINT_STEP_RAD = 0.01
"""The returned path moves no joint more than this [rad] between waypoints."""
RELAXED_RADIUS_RAD = 0.2
"""States within this [rad] (every joint) of the start or goal are checked relaxed
(ArmClearanceChecker.valid(relaxed=True)): the arm may leave a wedged configuration."""
LIMIT_MARGIN_RAD = 0.02
"""Plans keep this far inside the joint position limits [rad] (the QP's dampers act near them)."""


@dataclass
class JointPlan:
    """A planning attempt: the path (k, 7) [rad] or None, and the wall time it took [s]."""

    path_rad: np.ndarray | None
    planning_time_s: float


def _ompl() -> tuple[object, object, object]:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
    ou.setLogLevel(ou.LOG_NONE)
    return ob, og, ou


def _densify(states: np.ndarray) -> np.ndarray:
    """Waypoints (k, 7) with no joint moving more than WAYPOINT_STEP_RAD between neighbours."""
    out = [states[0]]
    for a, b in zip(states[:-1], states[1:]):
        steps = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / WAYPOINT_STEP_RAD)))
        out.extend(a + (b - a) * (k / steps) for k in range(1, steps + 1))
    return np.array(out)


def plan_joint_path(checker: ArmClearanceChecker, q_from_rad: np.ndarray, q_to_rad: np.ndarray,
                    time_cap_s: float) -> JointPlan:
    """RRT-Connect from q_from to q_to [rad] (7,) through `checker`-valid configurations, then
    simplification, within `time_cap_s` [s] in all; JointPlan(None, ...) when none is found."""
    ob, og, _ = _ompl()
    started = time.perf_counter()
    checker.relax_for(q_from_rad)
    n = iiwa.NUM_JOINTS
    space = ob.RealVectorStateSpace(n)  # type: ignore[attr-defined]
    bounds = ob.RealVectorBounds(n)  # type: ignore[attr-defined]
    for j in range(n):                   # the margin, widened to hold start and goal (the QP may end nearer)
        ends = (float(q_from_rad[j]), float(q_to_rad[j]))
        bounds.setLow(j, min(float(iiwa.JOINT_LOWER_RAD[j]) + LIMIT_MARGIN_RAD, *ends))
        bounds.setHigh(j, max(float(iiwa.JOINT_UPPER_RAD[j]) - LIMIT_MARGIN_RAD, *ends))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)  # type: ignore[attr-defined]
    buffer = np.zeros(n)

    def is_valid(state: object) -> bool:
        for j in range(n):
            buffer[j] = state[j]  # type: ignore[index]
        near_end = (float(np.max(np.abs(buffer - q_from_rad))) < RELAXED_RADIUS_RAD
                    or float(np.max(np.abs(buffer - q_to_rad))) < RELAXED_RADIUS_RAD)
        return checker.valid(buffer, relaxed=near_end)

    setup.setStateValidityChecker(is_valid)
    start, goal = space.allocState(), space.allocState()
    for j in range(n):
        start[j], goal[j] = float(q_from_rad[j]), float(q_to_rad[j])
    setup.setStartAndGoalStates(start, goal)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(STATE_RESOLUTION)
    setup.setPlanner(og.RRTConnect(info))  # type: ignore[attr-defined]
    solved = setup.solve(time_cap_s)
    if not (bool(solved) and setup.haveExactSolutionPath()):
        return JointPlan(None, time.perf_counter() - started)
    left = time_cap_s - (time.perf_counter() - started)
    if left > 0.0:
        setup.simplifySolution(min(SIMPLIFY_MAX_S, SIMPLIFY_SHARE * left))
    path = setup.getSolutionPath()
    states = np.array([[path.getState(i)[j] for j in range(n)] for i in range(path.getStateCount())])
    return JointPlan(_densify(states), time.perf_counter() - started)
