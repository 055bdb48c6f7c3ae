"""Planner interface: pure task-space logic (no PyBullet), x [m] in, v_des [m/s] out."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import Any, ClassVar

import numpy as np

from ..core import floatvec as fv
from ..core.config import Option
from ..core.errors import InputError
from ..core.floatvec import FloatVec
from ..core.obstacles import Obstacle

MAX_SPEED_M_S = 0.3
"""Default Cartesian speed cap of the end effector [m/s]."""
ATTRACTIVE_GAIN_1_S = 8.0
"""Default attractive-potential gain k in v = k (x_goal - x) [1/s]; saturates at the speed cap
beyond max_speed / k = 37.5 mm from the goal."""


Clearances = Sequence[tuple[float, FloatVec]]
"""Per obstacle: the surface distance [m] of a point and the unit outward normal there
(Obstacle.distance_and_normal_floats)."""


class Mode(IntEnum):
    """The planner's discrete state, recorded every step in trajectory.npz's `mode`."""

    GO_TO_GOAL = 0
    FOLLOW_BOUNDARY = 1


MODE_NAMES = {int(m): m.name for m in Mode}


@dataclass(slots=True)
class PlannerOutput:
    """What a planner commands this step, in the world frame (read-only by convention: not
    frozen, because a frozen dataclass costs ~0.6 us more to build, every control step). The
    followed tangent and normal may be given as floats: `tangent_world` and `normal_world` make
    the arrays when read (a loop that never reads them pays for no array)."""

    v_des_world: np.ndarray              # (3,) desired EE velocity [m/s]
    mode: Mode
    tangent: Sequence[float] | None = None
    """(3,) unit direction followed [1], FOLLOW_BOUNDARY only (floats or an array)."""
    normal: Sequence[float] | None = None
    """(3,) unit outward obstacle normal at x [1] (floats or an array)."""

    @property
    def tangent_world(self) -> np.ndarray | None:
        """The followed unit direction (3,) as an array (None outside FOLLOW_BOUNDARY)."""
        return None if self.tangent is None else np.asarray(self.tangent, dtype=float)

    @property
    def normal_world(self) -> np.ndarray | None:
        """The unit outward obstacle normal (3,) at x as an array (None when not given)."""
        return None if self.normal is None else np.asarray(self.normal, dtype=float)


MAX_PLANNER_SPEED_M_S = 5.0
"""A speed cap above this [m/s] is faster than any of the robots moves (iiwa EE ~2 m/s, Husky 1 m/s)."""
MAX_GAIN_1_S = 240.0
"""A gain above the 240 Hz control rate [1/s] corrects more than the whole error in one step."""
MAX_LENGTH_M = 10.0
"""A planner length above the scenarios' coordinate bound [m] (core.scenario.MAX_COORDINATE_M)."""
MAX_MARGIN_M = 0.5
"""A clearance margin above half a metre [m] leaves the arm (reach ~1.2 m) no room."""


def bounded(default: float, unit: str, maximum: float, reason: str, help: str = "") -> Any:
    """A float planner parameter >= 0 with its unit and upper bound, as an Option in the field's
    metadata (checked by PlannerParams, like every configuration number)."""
    return field(default=default, metadata={"option": Option("float", help, unit=unit, minimum=0.0,
                                                             maximum=maximum, reason=reason)})


@dataclass(frozen=True)
class PlannerParams:
    """Parameters common to every planner; subclasses add their own fields (floats through `bounded`)."""

    max_speed: float = bounded(MAX_SPEED_M_S, "m/s", MAX_PLANNER_SPEED_M_S, "faster than any robot here moves")
    attractive_gain: float = bounded(ATTRACTIVE_GAIN_1_S, "1/s", MAX_GAIN_1_S, "the 240 Hz control rate")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            opt = f.metadata.get("option")
            if opt is not None and isinstance(value, float):
                opt.check(value, f.name)
            elif isinstance(value, float) and (not math.isfinite(value) or value < 0.0):
                raise InputError(f.name, f"must be a finite number >= 0, got {value}")
        if self.max_speed <= 0.0:
            raise InputError("max_speed", "must be > 0")


def cap_speed(v: np.ndarray, max_speed: float) -> np.ndarray:
    """v scaled down (direction kept) so that |v| <= max_speed."""
    speed = math.sqrt(float(v @ v))
    return v * (max_speed / speed) if speed > max_speed else v


def cap_speed_floats(v: FloatVec, max_speed: float) -> FloatVec:
    """`cap_speed` on floats: v [m/s] scaled down (direction kept) so that |v| <= max_speed."""
    speed = fv.norm(v)
    return fv.scale(max_speed / speed, v) if speed > max_speed else v


def attractive_velocity(x_world: np.ndarray, goal_world: np.ndarray, params: PlannerParams) -> np.ndarray:
    """-grad of U = k/2 |x - goal|^2, capped at the speed limit [m/s]."""
    return cap_speed(params.attractive_gain * (goal_world - x_world), params.max_speed)


class Planner(ABC):
    """A task-space planner. `reset` before a trial, then `plan` once per control step."""

    name: ClassVar[str]
    Params: ClassVar[type[PlannerParams]] = PlannerParams

    def __init__(self, goal_world: np.ndarray, d_min: float, params: PlannerParams | None = None,
                 robot_base_world: np.ndarray | None = None) -> None:
        self.goal_world = np.asarray(goal_world, dtype=float).copy()
        self.d_min = float(d_min)
        self.params = self.Params() if params is None else params
        self.robot_base_world = (np.zeros_like(self.goal_world) if robot_base_world is None
                                 else np.asarray(robot_base_world, dtype=float).copy())
        """Where the robot stands [m]: a planner may prefer detours away from its body."""
        self.gave_up: str | None = None
        """Set (e.g. "loop") when the planner knows it cannot reach the goal: the trial stops
        with this status."""

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new trial; any random choice the planner makes comes from `rng`."""

    @abstractmethod
    def plan(self, x_world: np.ndarray, obstacles: Sequence[Obstacle],
             clearances: Clearances | None = None) -> PlannerOutput:
        """Desired EE velocity at x [m] given the obstacles as sensed now; `clearances`, when
        the caller has them, are every obstacle's `distance_and_normal_floats(x)` (a planner
        that needs them then does not compute them again)."""

    @classmethod
    def make_params(cls, values: dict[str, Any]) -> PlannerParams:
        """Params from a name -> value mapping; unknown names raise InputError."""
        allowed = {f.name: f for f in fields(cls.Params)}
        for key, value in values.items():
            if key not in allowed:
                raise InputError(f"{cls.name}.{key}", f"unknown parameter; allowed: {sorted(allowed)}")
            default = getattr(cls.Params(), key)
            if isinstance(default, float) and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise InputError(f"{cls.name}.{key}", f"must be a number, got {value!r}")
            if isinstance(default, str) and not isinstance(value, str):
                raise InputError(f"{cls.name}.{key}", f"must be a string, got {value!r}")
        coerced = {k: float(v) if isinstance(getattr(cls.Params(), k), float) else v
                   for k, v in values.items()}
        return cls.Params(**coerced)
