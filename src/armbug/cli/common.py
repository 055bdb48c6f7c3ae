"""What every command shares: the parser class, the trial options derived from core.config, and
turning parsed arguments into a scenario and a TrialConfig."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable, Collection
from dataclasses import dataclass
from types import ModuleType
from typing import Any, NoReturn

from ..core.config import SCENARIO_OPTIONS, Option, TrialConfig, scalar_options
from ..core.errors import InputError
from ..core.scenario import Scenario
from ..core.validate import parse_integer_text, parse_number_text

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print one line and exit with EXIT_BAD_INPUT."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def flag_of(name: str, opt: Option) -> str:
    """The CLI flag of a config option: its declared flag or --name-with-dashes."""
    return opt.flag or "--" + name.replace("_", "-")


def _converter(name: str, opt: Option) -> Callable[[str], Any]:
    """argparse `type=`: the option's parse and check; a bad value is an ArgumentTypeError (exit 2)."""
    def convert(text: str) -> Any:
        try:
            if opt.kind == "float":
                return parse_number_text(text, name, opt.minimum, opt.strict, opt.allow_inf, opt.unit)
            if opt.kind == "int":
                return parse_integer_text(text, name, int(opt.minimum or 0))
            return opt.check(text, name)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.problem) from None    # argparse names the flag

    convert.__name__ = name
    return convert


def add_option(p: argparse.ArgumentParser, name: str, opt: Option, default: Any) -> None:
    """One config option as a flag: type, default, allowed values and help from its Option."""
    kwargs: dict[str, Any] = {"dest": name, "default": default, "help": opt.describe(default),
                              "type": _converter(name, opt)}
    if opt.choices:
        kwargs["choices"] = list(opt.choices)
        kwargs["metavar"] = "{" + ",".join(opt.choices) + "}"
    elif opt.metavar:
        kwargs["metavar"] = opt.metavar
    p.add_argument(flag_of(name, opt), **kwargs)


@dataclass(frozen=True)
class ParamShortcut:
    """A flag that sets one parameter of a planner or controller, e.g. --arm-clearance."""

    flag: str
    table: str        # "planner_params" | "controller_params"
    param: str
    owner: str        # the planner or controller it applies to
    option: Option


PARAM_SHORTCUTS = (
    ParamShortcut("--tangent", "planner_params", "tangent", "boundary-following",
                  Option("str", "boundary-following: how the following plane is chosen",
                         choices=("seed", "goal", "up"))),
    ParamShortcut("--arm-clearance", "controller_params", "arm_clearance", "qp",
                  Option("float", "qp: distance every link keeps from every obstacle; the end-effector link "
                         "keeps min(D, d_min - its reach from the EE point) (result.json: ee_link_clearance)",
                         unit="m", minimum=0.0,
                         metavar="D")),
)


def add_config_options(p: argparse.ArgumentParser, skip: Collection[str] = ()) -> None:
    """Every scalar TrialConfig option as a flag, then --param NAME=VALUE and the shortcuts."""
    defaults = TrialConfig()
    for name, opt in scalar_options():
        if name not in skip:
            add_option(p, name, opt, getattr(defaults, name))
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="planner parameter, e.g. fat_guard=0.02 (repeatable; a number or a word)")
    for cut in PARAM_SHORTCUTS:
        p.add_argument(cut.flag, dest=cut.param, default=None, type=_converter(cut.flag, cut.option),
                       choices=list(cut.option.choices) or None, metavar=cut.option.metavar,
                       help=cut.option.describe(f"the {cut.owner} default"))


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    """--seed, --suite (from core.config's SCENARIO_OPTIONS) and --scenario FILE.json."""
    for name, opt in SCENARIO_OPTIONS.items():
        add_option(p, name, opt, "seed" if name == "suite" else 0)
    p.add_argument("--scenario", metavar="FILE.json", help="read the scenario from a JSON file")


def _param_value(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def planner_params(args: argparse.Namespace) -> dict[str, Any]:
    """--param NAME=VALUE items (numbers parsed) and the planner shortcuts."""
    params: dict[str, Any] = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InputError("--param", f"expected NAME=VALUE, got {item!r}")
        params[name.strip()] = _param_value(value.strip())
    return params


def config_from_args(args: argparse.Namespace, **override: Any) -> TrialConfig:
    """The TrialConfig the flags describe; a shortcut for another planner/controller is bad input."""
    tables: dict[str, dict[str, Any]] = {"planner_params": planner_params(args), "controller_params": {}}
    values: dict[str, Any] = {name: getattr(args, name) for name, _ in scalar_options() if hasattr(args, name)}
    values.update(override)
    for cut in PARAM_SHORTCUTS:
        value = getattr(args, cut.param, None)
        if value is None:
            continue
        owner = values.get("controller") if cut.table == "controller_params" else None
        if owner is not None and owner != cut.owner:
            raise InputError(cut.flag, f"applies to --controller {cut.owner} only")
        tables[cut.table][cut.param] = value
    return TrialConfig(**{**values, **tables})


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """--scenario FILE.json, else the suite's scenario of --seed."""
    from ..core.scenario import make_scenario

    if args.scenario:
        return Scenario.from_json(args.scenario)
    return make_scenario(args.suite, args.seed)


def viz_module(module: str) -> ModuleType:
    """Import armbug.viz.<module>, or bad input naming the extra that provides it."""
    try:
        return importlib.import_module(f"armbug.viz.{module}")
    except ImportError as exc:
        raise InputError("viz", f"needs the viz extra ({exc.name} is missing): pip install 'armbug[viz]'") from None


def positive_int(text: str) -> int:
    """argparse `type=`: an integer >= 1."""
    try:
        return parse_integer_text(text, "value", 1)
    except InputError as exc:
        raise argparse.ArgumentTypeError(exc.problem) from None


def non_negative_int(text: str) -> int:
    """argparse `type=`: an integer >= 0."""
    try:
        return parse_integer_text(text, "value", 0)
    except InputError as exc:
        raise argparse.ArgumentTypeError(exc.problem) from None


def finite_float(text: str) -> float:
    """argparse `type=`: a finite number."""
    try:
        return parse_number_text(text, "value")
    except InputError as exc:
        raise argparse.ArgumentTypeError(exc.problem) from None
