"""Metrics of a finished trial, computed from its trajectory and scenario alone."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import effort, iiwa
from .geometry import shortest_path_around_ball_m
from .obstacles import PointObstacle, SphereObstacle
from .records import Trajectory
from .robot_spec import RobotSpec
from .scenario import Scenario
from .yardstick import planar_shortest_path_m

STALL_SPEED_M_S = 0.01
"""Below this EE speed [m/s] (away from the goal) the robot counts as stalled."""


def shortest_path_m(scenario: Scenario) -> float | None:
    """Analytic shortest EE path [m] for one point or sphere obstacle (the ball r + d_min);
    None when no closed form applies (several obstacles, boxes, moving obstacles). In 2-D the
    planar yardstick (core.yardstick: closed form or visibility graph)."""
    if scenario.dim == 2:
        return planar_shortest_path_m(scenario.start, scenario.target, scenario.obstacles, scenario.d_min)
    if len(scenario.obstacles) != 1:
        return None
    obstacle = scenario.obstacles[0]
    if not isinstance(obstacle, (PointObstacle, SphereObstacle)) or obstacle.moving:
        return None
    radius = obstacle.curvature_radius_m + scenario.d_min
    return shortest_path_around_ball_m(scenario.start, scenario.target, obstacle.center_world, radius)


def longest_stall_s(traj: Trajectory, goal_world: NDArray[np.float64], goal_tolerance_m: float) -> float:
    """Longest stretch [s] with EE speed below STALL_SPEED_M_S while away from the goal."""
    if len(traj) < 2:
        return 0.0
    dt = np.diff(traj.t)
    speed = np.linalg.norm(np.diff(traj.x, axis=0), axis=1) / dt
    away = np.linalg.norm(traj.x[1:] - goal_world, axis=1) > goal_tolerance_m
    stalled = (speed < STALL_SPEED_M_S) & away
    best = run = 0.0
    for is_stalled, step in zip(stalled, dt):
        run = run + step if is_stalled else 0.0
        best = max(best, run)
    return float(best)


def _finite_or_none(value: float) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


STOPPED_SPEED_M_S = 0.001
"""`time_stopped` adds up the steps whose end effector moved slower than this [m/s] (the
deadlock rule's speed): held still by a safe stop, waiting for an obstacle to pass, or stalled."""


def trial_metrics(traj: Trajectory, scenario: Scenario, goal_tolerance_m: float,
                  max_speed_m_s: float, arm: RobotSpec | None = None) -> dict[str, Any]:
    """The metrics named in DESIGN.md (and a few more), JSON-ready. `time_ratio` is the time
    over the minimum time, shortest path / speed cap; joint ratios against `arm`'s limits
    (default the iiwa's)."""
    spec = iiwa.IIWA14 if arm is None else arm
    path_length = float(np.sum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1)))
    shortest = shortest_path_m(scenario)
    has_arm = traj.q.shape[1] > 0
    arm_clearance = float(np.nanmin(traj.d_arm)) if has_arm else math.nan
    speed_ratio = (float(np.max(np.abs(traj.qd) / spec.joint_speed_limit_rad_s)) if has_arm else math.nan)
    if has_arm:
        room = np.minimum(traj.q - spec.joint_lower_rad, spec.joint_upper_rad - traj.q)
        limit_margin = float(np.min(room))
    else:
        limit_margin = math.nan
    ee_speed = np.linalg.norm(np.diff(traj.x, axis=0), axis=1) / np.diff(traj.t) if len(traj) > 1 else np.zeros(1)
    return {
        "time": float(traj.t[-1]),
        "path_length": path_length,
        "shortest_path": shortest,
        "path_ratio": path_length / shortest if shortest else None,
        "time_ratio": float(traj.t[-1]) * max_speed_m_s / shortest if shortest else None,
        "min_clearance_ee": float(np.min(traj.d_ee)),
        "min_clearance_arm": _finite_or_none(arm_clearance),
        "min_clearance_arm_per_obstacle": ([_finite_or_none(v) for v in np.nanmin(traj.d_arm_obstacles, axis=0)]
                                           if has_arm else None),
        "closest_link": int(traj.closest_link[int(np.nanargmin(traj.d_arm))]) if has_arm else None,
        "mode_switches": int(np.count_nonzero(np.diff(traj.mode))),
        "max_joint_speed_ratio": _finite_or_none(speed_ratio),
        "min_joint_limit_margin": _finite_or_none(limit_margin),
        "max_ee_speed": float(np.max(ee_speed)),
        "final_error": float(np.linalg.norm(traj.x[-1] - scenario.target)),
        "longest_stall": longest_stall_s(traj, scenario.target, goal_tolerance_m),
        "time_stopped": float(np.sum(np.diff(traj.t)[ee_speed < STOPPED_SPEED_M_S])) if len(traj) > 1 else 0.0,
        "steps": len(traj),
    }


def effort_metrics(traj: Trajectory, torque_limit_n_m: NDArray[np.float64] | None) -> dict[str, Any]:
    """The effort metrics of DESIGN.md ("Actuation and effort"), JSON-ready: the torque ones
    (effort_torque [N^2 m^2 s], effort_dynamic, energy [J], max_torque_ratio) where the record
    holds every step's torque (dynamic iiwa), else None; effort_accel [rad^2/s^3] for an arm;
    jerk_ee [m^2/s^5] always; tracking_error [m] where the record holds a reference (torque).
    max_torque_ratio is None, too, for an arm with no torque limits (`torque_limit_n_m` None: a
    URDF whose efforts are 0 or absent)."""
    stepped = slice(0, max(len(traj) - 1, 0))               # the rows a step was taken from
    tau, gravity = traj.tau[stepped], traj.tau_gravity[stepped]
    has_tau = traj.q.shape[1] > 0 and tau.shape[0] > 0 and bool(np.all(np.isfinite(tau)))
    has_gravity = has_tau and bool(np.all(np.isfinite(gravity)))
    has_ref = len(traj) > 0 and bool(np.all(np.isfinite(traj.x_ref)))
    out: dict[str, Any] = {
        "effort_torque": effort.effort_torque(traj.t, traj.tau) if has_tau else None,
        "effort_dynamic": effort.effort_dynamic(traj.t, traj.tau, traj.tau_gravity) if has_gravity else None,
        "energy": effort.energy(traj.t, traj.tau, traj.qd) if has_tau else None,
        "effort_accel": effort.effort_accel(traj.t, traj.qd) if traj.q.shape[1] > 0 else None,
        "jerk_ee": effort.jerk_ee(traj.t, traj.x),
        "max_torque_ratio": (effort.max_torque_ratio(tau, torque_limit_n_m)
                             if has_tau and torque_limit_n_m is not None else None),
        "tracking_error": (float(np.max(np.linalg.norm(traj.x - traj.x_ref, axis=1))) if has_ref else None),
    }
    return out


def straight_line_ratio(path_length_m: float, scenario: Scenario) -> float | None:
    """Path length over the straight start-target distance (the yardstick where no analytic
    shortest path exists, e.g. clutter); None when start and target coincide."""
    straight = float(np.linalg.norm(scenario.target - scenario.start))
    return path_length_m / straight if straight > 0.0 else None
