"""`armbug sweep CONFIG.toml`: the grid, validated before anything runs.

    [grid]
    planners = ["go-to-goal", "potential-field", "boundary-following"]
    controllers = ["dls"]                 # dls | qp
    sims = ["dynamic"]                    # dynamic | kinematic | point
    suites = ["seed", "wide"]             # seed | wide | clutter | moving
    seeds = { start = 0, count = 200 }    # or an explicit list of non-negative integers
    noise = [0.0, 0.002, 0.005, 0.01]     # sensing noise sigma [m]

    [params]                              # "<planner or controller>.<parameter>" = [values]
    "boundary-following.fat_guard" = [0.0, 0.01]
    "qp.arm_clearance" = [0.1]

    [sweep]                               # optional
    max_time = 30.0                       # simulated seconds per trial
    trial_timeout = 120.0                 # wall-clock seconds per trial before it is an error
    save_trajectories = false             # trajectory .npz files beside the store
    max_trials = 100000                   # refuse larger grids (also --max-trials)

Every problem raises InputError naming the field and, where there is a list, the allowed values.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control import CONTROLLERS
from ..core.errors import InputError
from ..core.scenario import SUITES
from ..planners import PLANNERS, planner_class
from ..robots import SIM_MODES
from ..trial import MAX_TIME_S
from .spec import TrialSpec

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DEFAULT_MAX_TRIALS = 100_000
DEFAULT_TRIAL_TIMEOUT_S = 300.0
MAX_SEED = 2**32 - 1
GRID_KEYS = {"planners", "controllers", "sims", "suites", "seeds", "noise"}
SWEEP_KEYS = {"max_time", "trial_timeout", "save_trajectories", "max_trials"}
SECTIONS = {"grid", "params", "sweep"}


@dataclass(frozen=True)
class SweepConfig:
    """A validated sweep: the trials in a fixed order, and how to run them."""

    specs: tuple[TrialSpec, ...]
    trial_timeout: float
    save_trajectories: bool
    source: str


def _choices(grid: dict[str, Any], key: str, allowed: list[str], default: list[str] | None = None) -> list[str]:
    value = grid.get(key, default)
    if value is None:
        raise InputError(f"grid.{key}", f"missing; allowed values: {allowed}")
    if not isinstance(value, list) or not value:
        raise InputError(f"grid.{key}", f"must be a non-empty list; allowed values: {allowed}")
    for item in value:
        if item not in allowed:
            raise InputError(f"grid.{key}", f"unknown value {item!r}; allowed values: {allowed}")
    if len(set(value)) != len(value):
        raise InputError(f"grid.{key}", "lists a value twice")
    return list(value)


def _number(value: Any, field: str, minimum: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(field, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(field, f"must be finite, got {value}")
    if value < minimum:
        raise InputError(field, f"must be >= {minimum}, got {value}")
    return float(value)


def _integer(value: Any, field: str, minimum: int, maximum: int = MAX_SEED) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(field, f"must be an integer, got {value!r}")
    if not minimum <= value <= maximum:
        raise InputError(field, f"must be between {minimum} and {maximum}, got {value}")
    return value


def _seeds(value: Any) -> list[int]:
    if isinstance(value, dict):
        unknown = set(value) - {"start", "count"}
        if unknown:
            raise InputError(f"grid.seeds.{sorted(unknown)[0]}", "unknown key; allowed: ['count', 'start']")
        if "count" not in value:
            raise InputError("grid.seeds.count", "missing")
        start = _integer(value.get("start", 0), "grid.seeds.start", 0)
        count = _integer(value["count"], "grid.seeds.count", 1)
        if start + count - 1 > MAX_SEED:
            raise InputError("grid.seeds", f"seeds beyond {MAX_SEED}")
        return list(range(start, start + count))
    if isinstance(value, list) and value:
        seeds = [_integer(s, f"grid.seeds[{i}]", 0) for i, s in enumerate(value)]
        if len(set(seeds)) != len(seeds):
            raise InputError("grid.seeds", "lists a seed twice")
        return seeds
    raise InputError("grid.seeds", "must be { start = N, count = M } or a non-empty list of integers")


def _param_grid(raw: Any, planners: list[str], controllers: list[str]) -> dict[str, dict[str, list[Any]]]:
    """{owner: {parameter: [values]}} for the planners and controllers of the grid."""
    if not isinstance(raw, dict):
        raise InputError("params", "must be a table of \"owner.parameter\" = [values]")
    owners = set(PLANNERS) | set(CONTROLLERS)
    out: dict[str, dict[str, list[Any]]] = {}
    for name, values in raw.items():
        owner, dot, param = name.partition(".")
        field = f"params.{name}"
        if not dot or not param:
            raise InputError(field, "must be \"<planner or controller>.<parameter>\"")
        if owner not in owners:
            raise InputError(field, f"unknown planner or controller {owner!r}; allowed: {sorted(owners)}")
        if owner not in planners and owner not in controllers:
            raise InputError(field, f"{owner!r} is not in grid.planners or grid.controllers")
        if not isinstance(values, list) or not values:
            raise InputError(field, "must be a non-empty list of values")
        for value in values:
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(field, f"must be finite, got {value}")
            if not isinstance(value, (int, float, str, bool)):
                raise InputError(field, f"values must be numbers or strings, got {value!r}")
        out.setdefault(owner, {})[param] = list(values)
    for owner, params in out.items():   # each combination must build: names and types checked now
        for combo in _combinations(params):
            if owner in PLANNERS:
                planner_class(owner).make_params(combo)
            else:
                from ..control import make_controller
                make_controller(owner, combo)
    return out


def _combinations(params: dict[str, list[Any]]) -> list[dict[str, Any]]:
    if not params:
        return [{}]
    names = sorted(params)
    return [dict(zip(names, values)) for values in itertools.product(*(params[n] for n in names))]


def parse_sweep_config(data: Any, source: str = "<config>", max_trials: int | None = None) -> SweepConfig:
    """Validate a parsed TOML document and expand its grid (nothing runs, nothing is written)."""
    if not isinstance(data, dict):
        raise InputError("config", "must be a TOML document")
    unknown = set(data) - SECTIONS
    if unknown:
        raise InputError(sorted(unknown)[0], f"unknown section; allowed: {sorted(SECTIONS)}")
    grid = data.get("grid")
    if not isinstance(grid, dict):
        raise InputError("grid", "missing [grid] section")
    unknown = set(grid) - GRID_KEYS
    if unknown:
        raise InputError(f"grid.{sorted(unknown)[0]}", f"unknown key; allowed: {sorted(GRID_KEYS)}")
    planners = _choices(grid, "planners", list(PLANNERS))
    controllers = _choices(grid, "controllers", list(CONTROLLERS), ["dls"])
    sims = _choices(grid, "sims", list(SIM_MODES), ["dynamic"])
    suites = _choices(grid, "suites", list(SUITES), ["seed"])
    if "seeds" not in grid:
        raise InputError("grid.seeds", "missing: { start = N, count = M } or a list")
    seeds = _seeds(grid["seeds"])
    noise_raw = grid.get("noise", [0.0])
    if not isinstance(noise_raw, list) or not noise_raw:
        raise InputError("grid.noise", "must be a non-empty list of sigmas [m]")
    noise = [_number(v, f"grid.noise[{i}]") for i, v in enumerate(noise_raw)]
    params = _param_grid(data.get("params", {}), planners, controllers)
    sweep = data.get("sweep", {})
    if not isinstance(sweep, dict):
        raise InputError("sweep", "must be a table")
    unknown = set(sweep) - SWEEP_KEYS
    if unknown:
        raise InputError(f"sweep.{sorted(unknown)[0]}", f"unknown key; allowed: {sorted(SWEEP_KEYS)}")
    max_time = _number(sweep.get("max_time", MAX_TIME_S), "sweep.max_time", 1e-3)
    timeout = _number(sweep.get("trial_timeout", DEFAULT_TRIAL_TIMEOUT_S), "sweep.trial_timeout", 1e-3)
    save = sweep.get("save_trajectories", False)
    if not isinstance(save, bool):
        raise InputError("sweep.save_trajectories", f"must be true or false, got {save!r}")
    limit = max_trials if max_trials is not None else _integer(
        sweep.get("max_trials", DEFAULT_MAX_TRIALS), "sweep.max_trials", 1, 10**9)
    planner_combos = {p: _combinations(params.get(p, {})) for p in planners}
    controller_combos = {c: _combinations(params.get(c, {})) for c in controllers}
    size = sum(len(planner_combos[p]) for p in planners) * len(sims) * len(suites) * len(noise) * len(seeds) \
        * max(sum(len(controller_combos[c]) for c in controllers), 1)
    if size > limit:
        raise InputError("grid", f"has {size} trials, over the limit of {limit} (raise [sweep] max_trials "
                                 "or --max-trials)")
    specs: dict[str, TrialSpec] = {}
    for planner, sim, suite, sigma in itertools.product(planners, sims, suites, noise):
        for p_params, controller in itertools.product(planner_combos[planner], controllers):
            for c_params in controller_combos[controller]:
                for seed in seeds:
                    spec = TrialSpec(suite=suite, seed=seed, planner=planner, controller=controller, sim=sim,
                                     noise=sigma, planner_params=p_params, controller_params=c_params,
                                     max_time=max_time)
                    specs.setdefault(spec.key, spec)      # the point sim ignores the controller
    return SweepConfig(specs=tuple(specs.values()), trial_timeout=timeout, save_trajectories=save,
                       source=source)


def load_sweep_config(path: str | Path, max_trials: int | None = None) -> SweepConfig:
    """Read, parse and validate CONFIG.toml."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError("config", f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InputError("config", f"{path} is not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("config", f"{path} is not valid TOML: {exc}") from None
    return parse_sweep_config(data, str(path), max_trials)
