"""A plan's time law: TOPP-RA within the joint speed and acceleration limits and the EE speed cap.

`time_plan(path, ...)` fits a cubic spline through the joint path (k, n) [rad] over its
joint-space arc length s and asks TOPP-RA (`toppra`) for the fastest s(t) from rest to rest
with |q̇_i| <= speed_i, |q̈_i| <= accel_i and the EE speed |dx/ds| ṡ <= the cap. The EE cap
is a path velocity bound, ṡ <= cap / |dx/ds|, written as TOPP-RA's varying joint-velocity
constraint (joint i bound by |q_i'(s)| cap / |dx/ds|, which binds exactly ṡ). Constraints hold
at TOPP-RA's gridpoints; the limits are taken at LIMIT_FRACTION so that between gridpoints
(and with the tracker's feedback on top) the true limits hold -- tests sample densely.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

LIMIT_FRACTION = 0.9
"""The time law plans at this fraction of every limit (joint speed, acceleration, EE speed)."""
GRID_STEP_RAD = 0.01
"""TOPP-RA's gridpoints are this far apart [rad] along the path (its constraints hold there; at
0.03 rad the EE speed and the accelerations overshot by up to 15 % and 30 % between them) ..."""
MIN_GRIDPOINTS, MAX_GRIDPOINTS = 50, 600
"""... and at least / at most this many."""
KNOT_STEP_RAD = 0.05
"""The spline through the path has a knot every this [rad] (joint-space norm)."""
TINY_BOUND = 1e-9
"""A joint that does not move at s has this bound (TOPP-RA needs lower < upper)."""
MIN_LENGTH_RAD = 1e-6
"""A path shorter than this [rad] in joint space is a single point: zero duration."""


@dataclass
class TimedPlan:
    """q(t) [rad] and q̇(t) [rad/s] of a timed joint path, t from 0 to duration_s [s]."""

    trajectory: Any
    duration_s: float
    start_rad: np.ndarray
    end_rad: np.ndarray

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) at time t [s], clamped to [0, duration]: at rest outside."""
        if self.trajectory is None or t_s >= self.duration_s:
            return self.end_rad.copy(), np.zeros_like(self.end_rad)
        t = max(t_s, 0.0)
        q = np.asarray(self.trajectory(t), dtype=float)
        qd = np.asarray(self.trajectory(t, 1), dtype=float)
        return q, qd

    def states(self, t_from_s: float, step_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Plan times (m,) [s] from t_from to the end every step_s [s] (the end included), and
        the joint states (m, n) [rad] there."""
        times = np.append(np.arange(max(t_from_s, 0.0), self.duration_s, step_s), self.duration_s)
        if self.trajectory is None:
            return times, np.repeat(self.end_rad[None], len(times), axis=0)
        return times, np.asarray(self.trajectory(times), dtype=float).reshape(len(times), -1)


def _knots(path: np.ndarray) -> np.ndarray:
    """The spline's knots: the path's states KNOT_STEP_RAD apart (joint-space norm), both ends
    kept. A spline through a dense polyline wiggles at every kink; through these it is smooth."""
    keep, last = [0], path[0]
    for k in range(1, len(path) - 1):
        if float(np.linalg.norm(path[k] - last)) >= KNOT_STEP_RAD:
            keep.append(k)
            last = path[k]
    if float(np.linalg.norm(path[-1] - last)) < 0.5 * KNOT_STEP_RAD and len(keep) > 1:
        keep.pop()
    keep.append(len(path) - 1)
    out: np.ndarray = path[keep]
    return out


def time_plan(path_rad: np.ndarray, speed_limit_rad_s: np.ndarray, accel_limit_rad_s2: np.ndarray,
              ee_position: Callable[[np.ndarray], np.ndarray], ee_speed_cap_m_s: float) -> TimedPlan:
    """The fastest rest-to-rest time law of the joint path (k, n) [rad] within the joint speed
    (n,) [rad/s] and acceleration (n,) [rad/s^2] limits and the EE speed cap [m/s] (EE position
    of a configuration: `ee_position(q)` (3,) [m]), all at LIMIT_FRACTION."""
    import toppra as ta
    import toppra.constraint as constraint

    ta.setup_logging("CRITICAL")
    path = _knots(np.asarray(path_rad, dtype=float))
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    if len(path) < 2 or float(np.sum(steps)) < MIN_LENGTH_RAD:
        return TimedPlan(None, 0.0, path[0].copy(), path[-1].copy())
    s_way = np.concatenate([[0.0], np.cumsum(steps)])
    spline = ta.SplineInterpolator(s_way, path)
    grid = np.linspace(0.0, s_way[-1], int(np.clip(s_way[-1] / GRID_STEP_RAD, MIN_GRIDPOINTS, MAX_GRIDPOINTS)))
    dq_ds = spline(grid, 1)                                                       # (G, n)
    positions = np.array([ee_position(q) for q in spline(grid)])                  # (G, 3)
    dx_ds = np.gradient(positions, grid, axis=0)                                  # (G, 3)
    sdot_max = LIMIT_FRACTION * ee_speed_cap_m_s / np.maximum(np.linalg.norm(dx_ds, axis=1), 1e-9)   # (G,)
    speed = LIMIT_FRACTION * np.asarray(speed_limit_rad_s, dtype=float)
    accel = LIMIT_FRACTION * np.asarray(accel_limit_rad_s2, dtype=float)

    def ee_bound(s: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(grid, s), 0, len(grid) - 1))
        bound = np.maximum(np.abs(dq_ds[k]) * sdot_max[k], TINY_BOUND)
        return np.stack([-bound, bound], axis=1)

    constraints = [constraint.JointVelocityConstraint(np.stack([-speed, speed], axis=1)),
                   constraint.JointAccelerationConstraint(np.stack([-accel, accel], axis=1)),
                   constraint.JointVelocityConstraintVarying(ee_bound)]
    algorithm = ta.algorithm.TOPPRA(constraints, spline, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    trajectory = algorithm.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise RuntimeError("TOPP-RA found no time law for the plan")
    return TimedPlan(trajectory, float(trajectory.duration), path[0].copy(), path[-1].copy())
