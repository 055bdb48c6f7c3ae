"""Tracking a joint-space path, and telling a stall from slow progress.

`JointPathTracker` turns a dense joint path (k, 7) [rad] into joint-velocity commands
[rad/s]: it heads for the first waypoint not yet within LOOKAHEAD_RAD, proportionally
(TRACK_GAIN_1_S), every joint scaled together so that none exceeds TRACK_SPEED_FRACTION of its
speed limit. The path was checked at the arm clearance, so following it closely keeps it.

`StallDetector` measures progress over a window, not speed at one step: stalled when the
EE moved less than `move_m` over the last `window_s`, or when its best distance to the goal
has not improved by `progress_m` for `progress_window_s` (creeping at 0.2 mm/s, or circling).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

LOOKAHEAD_RAD = 0.02
"""A waypoint counts as passed within this [rad] (every joint)."""
FINAL_TOLERANCE_RAD = 0.002
"""The last waypoint is reached within this [rad] (every joint)."""
TRACK_GAIN_1_S = 8.0
"""Proportional gain towards the carrot waypoint [1/s]."""
TRACK_SPEED_FRACTION = 0.6
"""No joint is commanded faster than this fraction of its speed limit (0.3 left `clutter` 54,
seeds 50-99, 0.23 m short at 30 s after 17 s of tracking; the smallest arm clearance of the
fallback trials is the same at 0.6)."""
STALL_WINDOW_S = 1.0
STALL_MOVE_M = 0.01
"""Stalled: the EE moved less than this [m] in STALL_WINDOW_S [s] ..."""
STALL_PROGRESS_WINDOW_S = 5.0
STALL_PROGRESS_M = 0.01
"""... or its best goal distance improved less than this [m] in STALL_PROGRESS_WINDOW_S [s]."""


class JointPathTracker:
    """See the module docstring; `command(q)` each step until `done`."""

    def __init__(self, path_rad: np.ndarray, speed_limit_rad_s: np.ndarray) -> None:
        self.path_rad = path_rad                       # (k, 7)
        self.speed_limit_rad_s = speed_limit_rad_s     # (7,)
        self.index = 0
        self.done = False

    def command(self, q_rad: np.ndarray) -> np.ndarray:
        """Joint velocities [rad/s] (7,) towards the path at q [rad]."""
        last = len(self.path_rad) - 1
        while self.index < last and float(np.max(np.abs(self.path_rad[self.index] - q_rad))) < LOOKAHEAD_RAD:
            self.index += 1
        error = self.path_rad[self.index] - q_rad
        if self.index == last and float(np.max(np.abs(error))) < FINAL_TOLERANCE_RAD:
            self.done = True
        qd = TRACK_GAIN_1_S * error
        if self.index < last:                          # cruise between waypoints
            qd = error * (TRACK_SPEED_FRACTION / max(float(np.max(np.abs(error) / self.speed_limit_rad_s)), 1e-12))
        ratio = float(np.max(np.abs(qd) / self.speed_limit_rad_s))
        if ratio > TRACK_SPEED_FRACTION:
            qd *= TRACK_SPEED_FRACTION / ratio
        out: np.ndarray = qd
        return out


class StallDetector:
    """See the module docstring; `update` once per control step of `dt_s` [s]."""

    def __init__(self, dt_s: float, window_s: float = STALL_WINDOW_S, move_m: float = STALL_MOVE_M,
                 progress_window_s: float = STALL_PROGRESS_WINDOW_S, progress_m: float = STALL_PROGRESS_M) -> None:
        self.window_steps = max(1, int(math.ceil(window_s / dt_s)))
        self.progress_steps = max(1, int(math.ceil(progress_window_s / dt_s)))
        self.move_m, self.progress_m = move_m, progress_m
        self.clear()

    def clear(self) -> None:
        """Forget the history (after the arm was moved on purpose)."""
        self._recent: deque[np.ndarray] = deque(maxlen=self.window_steps + 1)
        self._best_goal_m = math.inf
        self._since_best = 0

    def update(self, x_world: np.ndarray, goal_distance_m: float) -> bool:
        """Record this step's EE position [m] and goal distance [m]; whether the robot is stalled."""
        self._recent.append(np.array(x_world, dtype=float))
        if goal_distance_m < self._best_goal_m - self.progress_m:
            self._best_goal_m, self._since_best = goal_distance_m, 0
        else:
            self._since_best += 1
        if self._since_best > self.progress_steps:
            return True
        if len(self._recent) <= self.window_steps:
            return False
        return float(np.linalg.norm(self._recent[-1] - self._recent[0])) < self.move_m
