"""The trial configuration: everything besides the scenario that determines a trial."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .errors import InputError
from .sensing import FILTER_TIME_S

SIM_MODES = ("dynamic", "kinematic", "point")
"""`dynamic`: PyBullet physics; `kinematic`: perfect tracking; `point`: the EE alone."""
GOAL_TOLERANCE_M = 0.005
"""A trial has reached its target within this distance [m]."""
MAX_TIME_S = 30.0
"""Simulated time before a trial times out [s]."""
DEADLOCK_SPEED_M_S = 0.001
"""Below this EE speed [m/s] the robot counts as standing still ..."""
DEADLOCK_TIME_S = 2.0
"""... and standing still this long [s] away from the goal ends the trial as a deadlock."""
STATUSES = ("reached", "timeout", "deadlock", "collision")


@dataclass(frozen=True)
class TrialConfig:
    """Everything besides the scenario that determines a trial."""

    planner: str = "boundary-following"
    controller: str = "dls"
    sim: str = "dynamic"
    planner_params: dict[str, Any] = field(default_factory=dict)
    controller_params: dict[str, Any] = field(default_factory=dict)
    noise: float = 0.0            # sensing noise sigma [m] on EE and obstacle positions
    max_time: float = MAX_TIME_S  # [s]
    deadlock_time: float = DEADLOCK_TIME_S  # [s] of standstill that ends a trial; inf: never
    sensing_filter: float = FILTER_TIME_S   # tau [s] of the noisy-sensing filter; 0: raw measurements

    def __post_init__(self) -> None:
        if self.sim not in SIM_MODES:
            raise InputError("sim", f"unknown sim {self.sim!r}; use one of {list(SIM_MODES)}")
        if not (isinstance(self.noise, (int, float)) and math.isfinite(self.noise) and self.noise >= 0):
            raise InputError("noise", f"must be a finite number >= 0 [m], got {self.noise!r}")
        if not (math.isfinite(self.max_time) and self.max_time > 0):
            raise InputError("max_time", f"must be a finite number > 0 [s], got {self.max_time!r}")
        if not (math.isfinite(self.sensing_filter) and self.sensing_filter >= 0):
            raise InputError("sensing_filter", f"must be a finite number >= 0 [s], got {self.sensing_filter!r}")
        if not self.deadlock_time > 0:
            raise InputError("deadlock_time", f"must be > 0 [s] (inf: never), got {self.deadlock_time!r}")
