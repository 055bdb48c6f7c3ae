"""What every command shares: the parser class, the trial options derived from core.config, and
turning parsed arguments into a scenario and a TrialConfig."""

from __future__ import annotations

import argparse
import importlib
import signal
import textwrap
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, NoReturn

from ..core.config import COMMAND_OPTIONS, MAX_ARM_CLEARANCE_M, SCENARIO_OPTIONS, Option, TrialConfig, scalar_options
from ..core.errors import InputError
from ..core.robot_spec import RobotSpec
from ..core.scenario import Scenario
from ..core.validate import parse_integer_text, parse_number_text

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2
SIGNAL_EXIT_BASE = 128
"""A command stopped by signal N exits with 128 + N (SIGINT 130, SIGTERM 143), as shells do."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: unwinds like Ctrl-C, so the workers are stopped and the store closed."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """128 + the signal number."""
        return SIGNAL_EXIT_BASE + self.signum


class SignalPolicy:
    """Whether this process is the `armbug` command itself (main() called without argv): then, once a
    signal has interrupted a command, later SIGINT/SIGTERM stay ignored until the process exits, so
    the first signal decides the exit status and the resume line is always printed. Called in-process
    (tests, an API user), the previous handlers come back."""

    process_entry = False


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise Interrupted in the main thread; a second one during the clean-up is
    ignored (so the clean-up finishes). The previous handlers come back afterwards, except after an
    interruption in the `armbug` process itself (SignalPolicy)."""
    names = (signal.SIGINT, signal.SIGTERM)
    interrupted: list[int] = []

    def handler(signum: int, frame: object) -> None:
        for sig in names:
            signal.signal(sig, signal.SIG_IGN)
        if interrupted:                       # a signal already queued behind the first: ignore it
            return
        interrupted.append(signum)
        raise Interrupted(signum)

    previous = {sig: signal.signal(sig, handler) for sig in names}
    try:
        yield
    finally:
        if not (interrupted and SignalPolicy.process_entry):
            for sig, old in previous.items():
                signal.signal(sig, old)


MAX_CHOICES_METAVAR = 24
"""A flag's choices are printed as its {a,b,...} metavar up to this many characters; longer lists
are named by the flag (e.g. SUITE), and the help lists them, so no usage line runs off the terminal."""


def choices_metavar(name: str, choices: Collection[str]) -> str:
    """`{a,b,c}` for a short list of choices, else the option's name in capitals."""
    braced = "{" + ",".join(choices) + "}"
    return braced if len(braced) <= MAX_CHOICES_METAVAR else name.upper().replace("-", "_")


class TokenFormatter(argparse.HelpFormatter):
    """argparse's help, wrapped at spaces only: a name such as boundary-following never breaks."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False, break_long_words=False)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors, exit code 2 and help wrapped at spaces (TokenFormatter)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", TokenFormatter)
        super().__init__(*args, **kwargs)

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
            return opt.parse_text(text, name)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.problem) from None    # argparse names the flag

    convert.__name__ = name
    return convert


def add_option(p: argparse.ArgumentParser, name: str, opt: Option, default: Any, shown: str | None = None) -> None:
    """One config option as a flag: type, default, allowed values and help from its Option (`shown`
    words a default that is not a value, e.g. "all cores")."""
    kwargs: dict[str, Any] = {"dest": name, "default": default,
                              "help": opt.describe(default if shown is None else shown),
                              "type": _converter(name, opt)}
    if opt.choices:
        kwargs["choices"] = list(opt.choices)
        kwargs["metavar"] = choices_metavar(name, opt.choices)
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
                         unit="m", minimum=0.0, maximum=MAX_ARM_CLEARANCE_M, reason="the arm's reach is about 1.2 m",
                         metavar="D")),
)


def add_config_options(p: argparse.ArgumentParser, skip: Collection[str] = ()) -> None:
    """Every scalar TrialConfig option as a flag, then --param NAME=VALUE and the shortcuts."""
    defaults = TrialConfig()
    for name, opt in scalar_options():
        if name not in skip:
            add_option(p, name, opt, getattr(defaults, name))
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="planner parameter, e.g. fat_guard=0.02 (repeatable; a number or a word; "
                        f"default: the planner's own). Names: {planner_param_names()}")
    for cut in PARAM_SHORTCUTS:
        p.add_argument(cut.flag, dest=cut.param, default=None, type=_converter(cut.flag, cut.option),
                       choices=list(cut.option.choices) or None, metavar=cut.option.metavar,
                       help=cut.option.describe(shortcut_default(cut)))


def shortcut_default(cut: ParamShortcut) -> Any:
    """The value a shortcut flag leaves in place: its owner's (planner or controller) default."""
    from dataclasses import fields

    from ..control import CONTROLLERS
    from ..planners import planner_class

    params = CONTROLLERS[cut.owner][1] if cut.table == "controller_params" else planner_class(cut.owner).Params
    return next(f.default for f in fields(params) if f.name == cut.param)


def planner_param_names() -> str:
    """Every planner parameter with its default, grouped by the planners that have it, e.g.
    "max_speed=0.3 (all); fat_guard=0.01 (boundary-following, ...)"."""
    from dataclasses import fields

    from ..core.config import PLANNER_NAMES
    from ..core.validate import number_text
    from ..planners import planner_class

    owners: dict[str, list[str]] = {}            # "name=default" -> the planners with that default
    for planner in PLANNER_NAMES:
        for f in fields(planner_class(planner).Params):
            owners.setdefault(f"{f.name}={number_text(f.default)}", []).append(planner)
    by_owners: dict[tuple[str, ...], list[str]] = {}
    for name, planners in owners.items():
        by_owners.setdefault(tuple(planners), []).append(name)
    return "; ".join(f"{', '.join(names)} "
                     f"({'every planner' if len(planners) == len(PLANNER_NAMES) else ', '.join(planners)})"
                     for planners, names in by_owners.items())


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    """--seed, --suite (from core.config's SCENARIO_OPTIONS) and --scenario FILE.json."""
    for name, opt in SCENARIO_OPTIONS.items():
        add_option(p, name, opt, "seed" if name == "suite" else 0)
    p.add_argument("--scenario", metavar="FILE.json",
                   help="read the scenario from a JSON file instead of --suite/--seed (default: none)")


def add_command_option(p: argparse.ArgumentParser, name: str, default: Any, shown: str | None = None) -> None:
    """One of core.config's COMMAND_OPTIONS as a flag (bounded, with unit and default in its help)."""
    add_option(p, name, COMMAND_OPTIONS[name], default, shown)


PLOTS_DIR = "plots"
"""Where `armbug plot DIR` writes by default (cli.plot)."""
PLOT_SUFFIXES = (".png", ".svg")


def remove_stale_plots(out_dir: Path) -> None:
    """New results in `out_dir` make its plots/ (an earlier `armbug plot`) stale: remove it when it
    holds only plot files; otherwise leave it and say so on stderr."""
    import sys

    plots = out_dir / PLOTS_DIR
    if not plots.is_dir():
        return
    entries = list(plots.iterdir())
    if all(e.is_file() and not e.is_symlink() and e.suffix.lower() in PLOT_SUFFIXES for e in entries):
        for entry in entries:
            entry.unlink()
        plots.rmdir()
        return
    print(f"note: {plots} holds plots of earlier results and other files; it was left as it was "
          f"(armbug plot {out_dir} redraws them)", file=sys.stderr)


@contextmanager
def native_stdout_to_stderr() -> Iterator[None]:
    """File descriptor 1 pointed at stderr meanwhile: what native code prints (PyBullet's GUI
    banner, its OpenGL report) goes to stderr, and stdout keeps only the command's output (the
    --json document). Python's sys.stdout is flushed before and after."""
    import os
    import sys

    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:                               # no fd 1: nothing to protect
        yield
        return
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def add_full(p: argparse.ArgumentParser, *aliases: str) -> None:
    """--full: every result column on the terminal (in panels that fit its width)."""
    p.add_argument("--full", *aliases, dest="full", action="store_true",
                   help="every result column, in as many panels as the terminal's width needs (default: "
                        "the required columns and those that fit, the rest named below the table)")


def add_quiet(p: argparse.ArgumentParser) -> None:
    """--quiet: no progress bar or progress lines."""
    p.add_argument("--quiet", action="store_true",
                   help="no progress (default: a bar on a terminal, else a plain line every 10 s)")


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
        if name.strip() in params and params[name.strip()] != _param_value(value.strip()):
            raise InputError("--param", f"sets {name.strip()} twice ({params[name.strip()]} and {value.strip()}); "
                                        "give one")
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
        if cut.param in tables[cut.table]:
            raise InputError(cut.flag, f"and --param {cut.param}=... both set {cut.param}; give one")
        tables[cut.table][cut.param] = value
    if values.get("sim") == "point" and values.get("controller") == "qp":
        raise InputError("--controller", "qp keeps an arm clear, and --sim point has no arm (it moves the "
                                         "end-effector point alone); use --sim kinematic or dynamic, or drop "
                                         "--controller")
    return TrialConfig(**{**values, **tables})


ARM_OPTIONS = ("robot", "urdf", "ee_link", "speed_limit")
"""The options that name the arm (`armbug scenario` takes them too: the suites follow the arm)."""


def add_arm_options(p: argparse.ArgumentParser) -> None:
    """--robot, --urdf, --ee-link, --speed-limit (from core.config)."""
    defaults = TrialConfig()
    for name, opt in scalar_options():
        if name in ARM_OPTIONS:
            add_option(p, name, opt, getattr(defaults, name))


def arm_from_args(args: argparse.Namespace) -> RobotSpec | None:
    """The arm the arguments name (None: the husky); bad input for a bad --urdf or --ee-link."""
    values = {name: getattr(args, name) for name in ARM_OPTIONS if hasattr(args, name)}
    return TrialConfig(**values).arm()


def scenario_from_args(args: argparse.Namespace, arm: RobotSpec | None = None) -> Scenario:
    """--scenario FILE.json, else the suite's scenario of --seed (in `arm`'s workspace)."""
    from ..core.scenario import make_scenario

    if args.scenario:
        if args.suite != "seed":
            raise InputError("--scenario", f"names the whole scenario, so --suite {args.suite} would be ignored; "
                                           "give one of them (--seed still seeds the sensing noise)")
        return Scenario.from_json(args.scenario)
    return make_scenario(args.suite, args.seed, arm)


def viz_module(module: str) -> ModuleType:
    """Import armbug.viz.<module>, or bad input naming the extra that provides it."""
    try:
        return importlib.import_module(f"armbug.viz.{module}")
    except ImportError as exc:
        raise InputError("viz", f"needs the viz extra ({exc.name} is missing): pip install 'armbug[viz]'") from None


VIZ_LIBRARIES = ("matplotlib", "PIL", "plotly")
"""The third-party libraries of the viz extra (pyproject's [viz])."""


def require_viz(module: str) -> ModuleType:
    """armbug.viz.<module> after checking every viz library imports; else bad input with the install hint."""
    for name in VIZ_LIBRARIES:
        try:
            importlib.import_module(name)
        except ImportError:
            raise InputError("viz", f"needs the viz extra ({name} is missing): pip install 'armbug[viz]'") from None
    return viz_module(module)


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
