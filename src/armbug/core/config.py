"""The trial configuration, declared once: every option's type, default, unit, allowed values and help.

`TrialConfig` is everything besides the scenario that determines a trial; `TrialSpec` adds the
scenario's identity (suite, seed) and is what an experiment runs, stores and hashes. Each
option is one dataclass field whose metadata is an `Option`; the CLI flags (armbug.cli), the
sweep TOML keys (experiments.sweep_config), the store columns (experiments.store), result.json's
`config` object and the job payload all derive from these fields. A new option is one line here.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from .errors import InputError
from .robot_spec import NAMED_ARMS, RobotSpec, robot_spec
from .scenario import MAX_SEED, SUITES
from .sensing import FILTER_TIME_S
from .validate import check_choice, check_integer, check_number, number_text, parse_integer_text, parse_number_text

SIM_MODES = ("dynamic", "kinematic", "point")
"""`dynamic`: PyBullet physics; `kinematic`: perfect tracking; `point`: the EE alone."""
PLANNER_NAMES = ("go-to-goal", "potential-field", "boundary-following", "boundary-following-smooth", "bug2",
                 "arm-aware", "rrt-connect")
"""The planners' registry names (armbug.planners.PLANNERS has one class for each; a test checks it).
`arm-aware` and `rrt-connect` run with a supervisor (armbug.supervisors) over the trial loop."""
SUPERVISED_PLANNERS = ("arm-aware", "rrt-connect")
"""Planners whose trials an armbug.supervisors supervisor watches (arm simulations only)."""
CONTROLLER_NAMES = ("dls", "qp")
"""The controllers' registry names (armbug.control.CONTROLLERS; a test checks it)."""
GOAL_TOLERANCE_M = 0.005
"""A trial has reached its target within this distance [m]."""
MAX_TIME_S = 30.0
"""Simulated time before a 3-D trial times out [s] (the arm's default)."""
AUTO_MAX_TIME_S = 0.0
"""`max_time` 0 (the default): the limit comes from the scenario (`time_limit_s`)."""
PLANE_TIME_MULTIPLE = 6.0
"""A 2-D trial's default time limit: this many times the straight start-target line's time at the
planner's speed cap (a U's detour is ~1.6x the line, a circuit of the followed obstacle more)."""
DEADLOCK_SPEED_M_S = 0.001
"""Below this EE speed [m/s] the robot counts as standing still ..."""
DEADLOCK_TIME_S = 2.0
"""... and standing still this long [s] away from the goal ends the trial as a deadlock."""
STATUSES = ("reached", "timeout", "deadlock", "collision", "loop", "no_path", "stopped_safe")
"""`loop`: the planner came back to where it began following the boundary (it would circle for ever);
`no_path`: a supervised planner's joint-space planner found no path within its time cap;
`stopped_safe`: a protective stop -- the controller held the arm still (qd = 0) because a moving
obstacle closed in on a link faster than any joint velocity within the speed limits could get it
away (control.qp.outrun_rows), or pressed it towards static obstacles that leave it no way out
fast enough (a pinch: QpController._pinched), before anything touched; the trial ends there."""
MAX_NOISE_M = 0.1
"""Sensing noise above 10 cm [m] is half the seed's d_min: no planner is meant to work there."""
MAX_SIM_TIME_S = 3600.0
"""An hour of simulated time [s] (120x the seed's 30 s): the trajectory is allocated for it up front."""
MAX_FILTER_TIME_S = 10.0
"""A sensing filter slower than this [s] lags the whole trial."""
MAX_SEED_VALUE = MAX_SEED
"""numpy's SeedSequence takes any integer; 32 bits are plenty and keep the store's INTEGER column exact."""
ACTUATIONS = ("velocity", "torque")
"""`velocity`: PyBullet's velocity motors track the controller's joint speeds; `torque`:
computed-torque control through TORQUE_CONTROL (dynamic sim only)."""
ROBOT_NAMES = ("auto", *NAMED_ARMS, "husky")
"""`auto`: from the scenario's dimension (3-D -> iiwa, 2-D -> husky); the arms are core/robot_data's."""
ARM_NAMES = NAMED_ARMS
"""The named arms (3-D); any other serial arm comes with `urdf` and `ee_link`."""
MAX_TEXT_CHARS = 4096
"""A free-text option (a path, a link name) longer than this is refused."""
MAX_JOINT_SPEED_RAD_S = 100.0


@dataclass(frozen=True)
class Option:
    """How one configuration field is typed, checked and explained.

    `kind`: "str" (one of `choices`), "float" (>= or > `minimum`, <= `maximum`; `allow_inf` admits
    infinity), "int" (>= `minimum`, <= `maximum`) or "params" (a NAME -> value table owned by `owner`, "planner" or
    "controller"). `flag`, `grid_key`: the CLI flag and the sweep [grid] key (derived from the name
    when empty). `unit` is an SI unit such as "m" or "s" (empty: none). Every number has a `maximum`
(in `unit`) with its `reason`: what makes physical sense, so that a typo such as 1e308 is bad input
rather than NaN metrics or an 18 GiB allocation."""

    kind: str
    help: str
    unit: str = ""
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    maximum: float | None = None
    reason: str = ""
    strict: bool = False
    allow_inf: bool = False
    flag: str = ""
    grid_key: str = ""
    metavar: str | None = None
    owner: str = ""

    def check(self, value: Any, name: str) -> Any:
        """`value` normalised to the option's type (an int becomes a float for "float"), or InputError."""
        if self.kind == "str" and not self.choices:
            if not isinstance(value, str) or len(value) > MAX_TEXT_CHARS:
                raise InputError(name, f"must be a string of at most {MAX_TEXT_CHARS} characters, got {value!r}")
            return value
        if self.kind == "str":
            return check_choice(value, name, self.choices)
        if self.kind == "float":
            return check_number(value, name, self.minimum, self.strict, self.allow_inf, self.unit,
                                self.maximum, self.reason)
        if self.kind == "int":
            return check_integer(value, name, int(self.minimum or 0),
                                 None if self.maximum is None else int(self.maximum))
        return check_params(value, name)

    def parse_text(self, text: str, name: str) -> Any:
        """A value typed on the command line, parsed and checked like `check`, or InputError."""
        maximum = self.maximum
        if self.kind == "float":
            return parse_number_text(text, name, self.minimum, self.strict, self.allow_inf, self.unit,
                                     maximum, self.reason)
        if self.kind == "int":
            return parse_integer_text(text, name, int(self.minimum or 0), None if maximum is None else int(maximum))
        return self.check(text, name)

    def describe(self, default: Any) -> str:
        """Help text with the unit, the default and the allowed values, e.g. for `--help`."""
        parts = [self.help]
        if self.unit:
            parts.append(f"[{self.unit}]")
        if self.maximum is not None and self.minimum is not None:
            low = ">" if self.strict else ">="
            inf = " or inf" if self.allow_inf else ""
            parts.append(f"({low} {number_text(self.minimum)}, <= {number_text(self.maximum)}{inf};")
            parts.append(f"default {number_text(default)})")
        elif self.choices:
            parts.append(f"(one of {', '.join(self.choices)};")
            parts.append(f"default {number_text(default)})")
        else:
            parts.append(f"(default {number_text(default)})")
        return " ".join(parts)


def option(default: Any, kind: str, help: str, **more: Any) -> Any:
    """A dataclass field carrying its `Option` (see Option for the keywords)."""
    return field(default=default, metadata={"option": Option(kind=kind, help=help, **more)})


def params_option(owner: str, help: str) -> Any:
    """A dict field of `owner`'s ("planner" or "controller") named parameters."""
    return field(default_factory=dict, metadata={"option": Option(kind="params", help=help, owner=owner)})


def check_params(value: Any, name: str) -> dict[str, Any]:
    """A parameter table: string names -> finite numbers, strings or booleans."""
    if not isinstance(value, dict):
        raise InputError(name, f"must be a table of NAME = value, got {value!r}")
    out: dict[str, Any] = {}
    for key, item in value.items():
        if not isinstance(key, str) or not key:
            raise InputError(name, f"parameter names must be non-empty strings, got {key!r}")
        if isinstance(item, float) and not math.isfinite(item):
            raise InputError(f"{name}.{key}", f"must be finite, got {item}")
        if not isinstance(item, (int, float, str, bool)):
            raise InputError(f"{name}.{key}", f"must be a number, string or boolean, got {item!r}")
        out[key] = item
    return out


def _normal_value(value: Any) -> Any:
    """The canonical form for hashing: every non-bool number a float (0 and 0.0 are one value)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return float(value)


@dataclass(frozen=True)
class TrialConfig:
    """Everything besides the scenario that determines a trial (units in each field's Option)."""

    planner: str = option("boundary-following", "str", "task-space planner", choices=PLANNER_NAMES,
                          grid_key="planners")
    controller: str = option("dls", "str", "dls: damped least squares (EE only); qp: whole-arm clearance QP",
                             choices=CONTROLLER_NAMES, grid_key="controllers")
    sim: str = option("dynamic", "str", "simulation mode", choices=SIM_MODES, grid_key="sims")
    planner_params: dict[str, Any] = params_option("planner", "planner parameters NAME=VALUE")
    controller_params: dict[str, Any] = params_option("controller", "controller parameters NAME=VALUE")
    noise: float = option(0.0, "float", "sensing noise std dev on EE and obstacle positions", unit="m",
                          minimum=0.0, maximum=MAX_NOISE_M, reason="half the seed's d_min", metavar="SIGMA")
    max_time: float = option(AUTO_MAX_TIME_S, "float", "simulated time before the trial times out (0: from "
                             f"the scenario -- 3-D {MAX_TIME_S:g} s; 2-D {PLANE_TIME_MULTIPLE:g} x the straight "
                             "line's length / the speed cap)", unit="s",
                             minimum=0.0, maximum=MAX_SIM_TIME_S,
                             reason="the trajectory is allocated for it")
    deadlock_time: float = option(DEADLOCK_TIME_S, "float", "standstill away from the goal that ends the "
                                  "trial as a deadlock (inf: never)", unit="s", minimum=0.0, strict=True,
                                  allow_inf=True, maximum=MAX_SIM_TIME_S, reason="use inf for never")
    sensing_filter: float = option(FILTER_TIME_S, "float", "time constant of the noisy-sensing filter "
                                   "(0: raw measurements)", unit="s", minimum=0.0, maximum=MAX_FILTER_TIME_S,
                                   reason="a slower filter lags the whole trial")
    actuation: str = option("velocity", "str", "how the arm's joints are driven (torque: dynamic sim only)",
                            choices=ACTUATIONS, grid_key="actuations")
    robot: str = option("auto", "str", "robot (auto: iiwa for a 3-D scenario, husky for a 2-D one; "
                        "iiwa, panda, xarm6: the named arms; any other arm: --urdf and --ee-link)",
                        choices=ROBOT_NAMES, grid_key="robots")
    urdf: str = option("", "str", "any serial arm's URDF file, with --ee-link (empty: the named --robot)",
                       metavar="PATH")
    ee_link: str = option("", "str", "the --urdf link whose frame origin is the end-effector point", metavar="NAME")
    speed_limit: float = option(0.0, "float", "joint speed limit of every joint of a --urdf arm whose URDF gives "
                                "none (0: the URDF's)", unit="rad/s", minimum=0.0, maximum=MAX_JOINT_SPEED_RAD_S,
                                reason="no arm's joint turns faster")

    def __post_init__(self) -> None:
        for name, opt in config_options():
            object.__setattr__(self, name, opt.check(getattr(self, name), name))
        if self.actuation == "torque" and self.sim != "dynamic":
            raise InputError("actuation", f"torque actuation needs the dynamic sim, not {self.sim!r}")
        if self.urdf and self.robot not in ("auto",):
            raise InputError("urdf", f"--urdf names the arm, so --robot {self.robot} would be ignored; give one")
        if bool(self.urdf) != bool(self.ee_link):
            raise InputError("ee_link" if self.urdf else "urdf",
                             "--urdf PATH and --ee-link NAME go together" + (" (the link whose frame origin is "
                                                                             "the EE point)" if self.urdf else ""))
        if self.speed_limit > 0.0 and not self.urdf:
            raise InputError("speed_limit", "--speed-limit is for a --urdf arm (a named arm has its datasheet's)")

    def arm(self) -> RobotSpec | None:
        """The arm this configuration runs (None: the husky); InputError for a bad --urdf."""
        if self.robot == "husky":
            return None
        return robot_spec(self.robot, self.urdf, self.ee_link, self.speed_limit)

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain JSON-able data (result.json's `config`, the job payload)."""
        return {f.name: (dict(v) if isinstance(v := getattr(self, f.name), dict) else v) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "config") -> TrialConfig:
        """The inverse of `to_dict` (missing fields take their defaults; unknown ones are bad input)."""
        names = {name for name, _ in config_options()}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError(f"{where}.{unknown[0]}", f"unknown option; allowed: {sorted(names)}")
        return cls(**data)

    def canonical(self) -> dict[str, Any]:
        """The normalised form that is hashed: numbers as floats; the point sim has no controller."""
        data = {k: ({p: _normal_value(x) for p, x in v.items()} if isinstance(v, dict) else _normal_value(v))
                for k, v in self.to_dict().items()}
        if self.sim == "point":
            data["controller"], data["controller_params"] = None, {}
        return data


OPTIONAL_ARM_FIELDS = ("urdf", "ee_link", "speed_limit")
"""Options that are left out of the hashed form at their defaults (keys from before them stay)."""


def time_limit_s(config: TrialConfig, dim: int, straight_m: float, speed_cap_m_s: float) -> float:
    """The trial's time limit [s]: an explicit `max_time`, else (0) the arm's MAX_TIME_S in 3-D and
    PLANE_TIME_MULTIPLE x straight_m [m] / speed_cap [m/s] in 2-D (capped at MAX_SIM_TIME_S)."""
    if config.max_time > 0.0:
        return config.max_time
    if dim != 2:
        return MAX_TIME_S
    return min(MAX_SIM_TIME_S, max(MAX_TIME_S, PLANE_TIME_MULTIPLE * straight_m / speed_cap_m_s))


def config_options() -> list[tuple[str, Option]]:
    """(field name, Option) of every TrialConfig field, in declaration order."""
    return [(f.name, f.metadata["option"]) for f in fields(TrialConfig)]


def scalar_options() -> list[tuple[str, Option]]:
    """The options that are one value each (not parameter tables): CLI flags, grid axes, store columns."""
    return [(name, opt) for name, opt in config_options() if opt.kind != "params"]


SCENARIO_OPTIONS: dict[str, Option] = {
    "suite": Option(kind="str", help="scenario suite", choices=tuple(SUITES), grid_key="suites"),
    "seed": Option(kind="int", help="scenario and trial seed", minimum=0, maximum=MAX_SEED_VALUE,
                   reason="32-bit seeds", grid_key="seeds"),
}
"""The scenario's identity in a TrialSpec: which suite, which seed."""


class TrialSpec:
    """One trial of an experiment: the scenario (suite, seed) and its TrialConfig.

    `TrialSpec(suite, seed, config)` or `TrialSpec(suite, seed, planner=..., sim=..., ...)`; the
    config's fields read through (`spec.planner`)."""

    __slots__ = ("config", "seed", "suite")

    def __init__(self, suite: str, seed: int, config: TrialConfig | None = None, **options: Any) -> None:
        self.suite: str = SCENARIO_OPTIONS["suite"].check(suite, "suite")
        self.seed: int = SCENARIO_OPTIONS["seed"].check(seed, "seed")
        base = config if config is not None else TrialConfig()
        self.config: TrialConfig = replace(base, **options) if options else base

    def __getattr__(self, name: str) -> Any:
        if name in ("config", "seed", "suite") or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.config, name)

    def __getstate__(self) -> dict[str, Any]:
        return self.to_payload()

    def __setstate__(self, state: dict[str, Any]) -> None:
        other = TrialSpec.from_payload(state)
        self.suite, self.seed, self.config = other.suite, other.seed, other.config

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TrialSpec) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)

    def __repr__(self) -> str:
        return f"TrialSpec(suite={self.suite!r}, seed={self.seed}, config={self.config!r})"

    def to_payload(self) -> dict[str, Any]:
        """The compact job sent to a worker: plain dicts and scalars only."""
        return {"suite": self.suite, "seed": self.seed, "config": self.config.to_dict()}

    @classmethod
    def from_payload(cls, payload: dict[str, Any]) -> TrialSpec:
        """The inverse of `to_payload`."""
        return cls(payload["suite"], payload["seed"], TrialConfig.from_dict(payload["config"]))

    def canonical_json(self) -> str:
        """Sorted-key JSON of the normalised spec (what the key hashes)."""
        data = {"suite": self.suite, "seed": self.seed, **self.config.canonical()}
        for name in OPTIONAL_ARM_FIELDS:        # at their defaults they leave the key as it was
            if data[name] in ("", 0.0):
                del data[name]
        return json.dumps(data, sort_keys=True, separators=(",", ":"))

    @property
    def key(self) -> str:
        """SHA-256 of the canonical JSON: equal configurations share a key, any change makes a new one."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    def trial_config(self) -> TrialConfig:
        """The trial's configuration (without the scenario)."""
        return self.config


MAX_TRIALS_PER_SUITE = 100_000
"""`bench --trials/--wide` above this [trials] is refused before any spec is built."""
MAX_GRID_TRIALS = 10**6
"""The largest `max_trials` a sweep may raise its limit to [trials]: the grid is expanded in memory
before it runs (measured: about 0.5 kB and 0.1 ms per trial, so 10**6 trials take ~0.5 GB and
~2 min to expand; 9 x 10**8 would need ~400 GB)."""
MAX_WORKERS = 1024
"""`--workers` above this is refused; below it, it is capped at the number of trials and cores."""
MAX_FPS = 240.0
"""The simulation records 240 samples per second [1/s]: more frames would only repeat samples."""
MAX_HOLD_S = 60.0
"""The last frame is held at most this long [s]."""
MAX_FRAME_PX = 4096
"""Frame width and height up to 4K [px]."""
MAX_TRIAL_TIMEOUT_S = 86_400.0
"""A trial's wall-clock budget up to a day [s]."""
MAX_ARM_CLEARANCE_M = 0.5
"""Whole-arm clearance [m] beyond half a metre leaves the arm no room in its ~1.2 m reach."""

COMMAND_OPTIONS: dict[str, Option] = {
    "trials": Option("int", "seed-suite trials per planner (with --suite: that suite's)", minimum=0,
                     maximum=MAX_TRIALS_PER_SUITE, reason="a larger run is a sweep", metavar="N"),
    "wide": Option("int", "wide-suite trials per planner", minimum=0, maximum=MAX_TRIALS_PER_SUITE,
                   reason="a larger run is a sweep", metavar="M"),
    "workers": Option("int", "local worker processes, capped at the number of trials and of cores", minimum=1,
                      maximum=MAX_WORKERS, reason="one process per core is the most that helps", metavar="N"),
    "max_trials": Option("int", "refuse a grid with more trials than this", minimum=1, maximum=MAX_GRID_TRIALS,
                         reason="the grid is expanded in memory, ~0.5 kB per trial", metavar="N"),
    "trial_timeout": Option("float", "wall-clock budget of one trial before it is stored as an error", unit="s",
                            minimum=1e-3, maximum=MAX_TRIAL_TIMEOUT_S, reason="a day"),
    "fps": Option("float", "frames per second of the video", unit="1/s", minimum=0.0, strict=True,
                  maximum=MAX_FPS, reason="the simulation records 240 samples per second"),
    "hold": Option("float", "repeat the last frame this long", unit="s", minimum=0.0, maximum=MAX_HOLD_S,
                   reason="a minute", metavar="SECONDS"),
    "width": Option("int", "frame width", unit="px", minimum=16, maximum=MAX_FRAME_PX, reason="4K"),
    "height": Option("int", "frame height", unit="px", minimum=16, maximum=MAX_FRAME_PX, reason="4K"),
}
"""The commands' own numeric flags (bench, sweep, video), bounded like the trial options."""
