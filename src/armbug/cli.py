"""The `armbug` command line. Exit codes: 0 done, 2 bad input (one line on stderr), 1 internal."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from .core.errors import InputError

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _param_value(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def _add_trial_options(p: argparse.ArgumentParser) -> None:
    from .core.scenario import SUITES
    from .planners import PLANNERS
    from .robots import SIM_MODES

    p.add_argument("--planner", choices=list(PLANNERS), default="boundary-following")
    p.add_argument("--seed", type=_non_negative_int, default=0, help="scenario and trial seed (default 0)")
    p.add_argument("--suite", choices=list(SUITES), default="seed")
    p.add_argument("--scenario", metavar="FILE.json", help="read the scenario from a JSON file")
    p.add_argument("--sim", choices=list(SIM_MODES), default="dynamic")
    _add_controller_options(p)
    p.add_argument("--noise", type=_finite_float, default=0.0, metavar="SIGMA",
                   help="sensing noise std dev on EE and obstacle positions [m]")
    p.add_argument("--tangent", choices=["seed", "goal", "up"],
                   help="boundary-following: how the following plane is chosen (default up)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="planner parameter, e.g. fat_guard=0.02 (repeatable)")


def _add_controller_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=["dls", "qp"], default="dls",
                   help="dls: damped least squares (EE only); qp: whole-arm clearance QP")
    p.add_argument("--arm-clearance", type=_finite_float, default=None, metavar="D",
                   help="qp: distance every link keeps from every obstacle [m] (default 0.1)")


def _controller_params(args: argparse.Namespace) -> dict[str, Any]:
    if args.arm_clearance is None:
        return {}
    if args.controller != "qp":
        raise InputError("--arm-clearance", "applies to --controller qp only")
    if args.arm_clearance < 0:
        raise InputError("--arm-clearance", f"must be >= 0 [m], got {args.arm_clearance}")
    return {"arm_clearance": args.arm_clearance}


def _planner_params(args: argparse.Namespace) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise InputError("--param", f"expected NAME=VALUE, got {item!r}")
        params[name.strip()] = _param_value(value.strip())
    if args.tangent is not None:
        params["tangent"] = args.tangent
    return params


def _scenario(args: argparse.Namespace):
    from .core.scenario import Scenario, make_scenario

    if args.scenario:
        return Scenario.from_json(args.scenario)
    return make_scenario(args.suite, args.seed)


def _check_out_dir(path: str | None) -> Path | None:
    """--out DIR, checked before any work: an existing non-folder is bad input."""
    if path is None:
        return None
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} exists and is not a folder")
    return out


def _write_atomically(out_dir: Path, files: dict[str, Any]) -> None:
    """Write every file into a temporary folder inside out_dir, then move each into place:
    bad input or a crash leaves no half-written file."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".tmp-") as tmp:
        for name, writer in files.items():
            writer(Path(tmp) / name)
        for name in files:
            os.replace(Path(tmp) / name, out_dir / name)


def cmd_run(args: argparse.Namespace) -> int:
    from .trial import run_trial

    scenario = _scenario(args)
    params = _planner_params(args)
    out_dir = _check_out_dir(args.out)
    observers = []
    if args.gui:
        from .viz.debug import DebugDrawer

        observers.append(DebugDrawer())
    result = run_trial(scenario, planner=args.planner, sim=args.sim, controller=args.controller,
                       planner_params=params, controller_params=_controller_params(args),
                       noise=args.noise, seed=args.seed, gui=args.gui, observers=observers)
    result_dict = result.to_dict()
    result_dict["suite"] = None if args.scenario else args.suite
    if out_dir is not None:
        _write_atomically(out_dir, {
            "scenario.json": lambda p: p.write_text(scenario.to_json() + "\n"),
            "trajectory.npz": result.trajectory.save_npz,
            "result.json": lambda p: p.write_text(json.dumps(result_dict, indent=2) + "\n"),
        })
    print(json.dumps(result_dict, indent=2) if args.json else result.summary_line())
    return EXIT_OK


def cmd_scenario(args: argparse.Namespace) -> int:
    from .core.scenario import make_scenario

    print(make_scenario(args.suite, args.seed).to_json())
    return EXIT_OK


def cmd_bench(args: argparse.Namespace) -> int:
    from .experiments.bench import bench_jobs, run_jobs, summarize, write_outputs
    from .experiments.progress import print_table, progress_rows
    from .planners import planner_class
    from .trial import TrialConfig

    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    if not planners:
        raise InputError("--planners", "names no planner")
    for name in planners:
        planner_class(name)
    params = _planner_params(args)
    params_by_planner = {"boundary-following": params} if params else {}
    for name, values in params_by_planner.items():
        planner_class(name).make_params(values)
    config = TrialConfig(controller=args.controller, controller_params=_controller_params(args),
                         sim=args.sim, noise=args.noise)
    counts = {args.suite: args.trials} if args.suite else {"seed": args.trials, "wide": args.wide}
    jobs = bench_jobs(planners, counts, config, params_by_planner)
    if not jobs:
        raise InputError("--trials", "with --wide 0 there is nothing to run")
    out_dir = _check_out_dir(args.out)
    workers = args.workers or os.cpu_count() or 1
    rows = list(progress_rows(run_jobs(jobs, workers), len(jobs)))
    summary = summarize(rows)
    print_table(summary)
    if out_dir is not None:
        meta = {"trials": args.trials, "wide": 0 if args.suite else args.wide, "suite": args.suite,
                "trials_per_suite": counts, "workers": workers, "sim": args.sim,
                "controller": args.controller, "controller_params": config.controller_params,
                "noise": args.noise, "planners": planners,
                "planner_params": params_by_planner, "cpu_count": os.cpu_count()}
        write_outputs(out_dir, rows, summary, meta)
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    from .experiments.store import ResultsStore
    from .experiments.sweep import run_sweep
    from .experiments.sweep_config import load_sweep_config

    config = load_sweep_config(args.config, max_trials=args.max_trials)   # validated before anything runs
    store_path = Path(args.store) if args.store else Path(args.config).with_suffix(".sqlite")
    with ResultsStore(store_path) as store:
        summary = run_sweep(list(config.specs), store, workers=args.workers, scheduler=args.scheduler,
                            timeout_s=config.trial_timeout, save_trajectories=config.save_trajectories,
                            progress=not args.quiet)
    print(summary.line(store_path))
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    from .experiments.store import ResultsStore, export_csv, export_parquet

    if not args.csv and not args.parquet:
        raise InputError("export", "name an output: --csv FILE and/or --parquet FILE")
    with ResultsStore.open_existing(args.store) as store:
        if args.csv:
            print(f"{export_csv(store, args.csv)} rows -> {args.csv}")
        if args.parquet:
            print(f"{export_parquet(store, args.parquet)} rows -> {args.parquet}")
    return EXIT_OK


def _viz(module: str):  # type: ignore[no-untyped-def]
    """Import armbug.viz.<module>, or bad input naming the extra that provides it."""
    import importlib

    try:
        return importlib.import_module(f".viz.{module}", __package__)
    except ImportError as exc:
        raise InputError("viz", f"needs the viz extra ({exc.name} is missing): pip install 'armbug[viz]'") from None


def cmd_report(args: argparse.Namespace) -> int:
    from .experiments.report import REPORT_HEADER, group_rows, markdown_report, report_cells
    from .experiments.store import ResultsStore

    path = Path(args.store)
    replays = _replay_specs(args.replay) if args.html else []
    for flag, target in (("--md", args.md), ("--html", args.html)):
        if target and not Path(target).resolve().parent.is_dir():
            raise InputError(flag, f"the folder of {target} does not exist")
    if path.is_dir():                                     # a bench folder: its summary table
        from .experiments.bench import markdown_table

        summary_file = path / "summary.json"
        if not summary_file.is_file():
            raise InputError("STORE", f"{path} holds no summary.json (not a bench folder)")
        markdown = markdown_table(json.loads(summary_file.read_text())["groups"]) + "\n"
        print(markdown, end="")
    else:
        with ResultsStore.open_existing(path) as store:
            groups = group_rows(store.rows())
        from rich.console import Console
        from rich.markup import escape
        from rich.table import Table

        table = Table(title=f"armbug report {path}")
        for name in REPORT_HEADER:
            table.add_column(escape(name), no_wrap=name in ("planner", "params"))
        for cells in report_cells(groups):
            table.add_row(*(escape(c) for c in cells))
        Console(width=max(240, Console().width)).print(table)
        markdown = markdown_report(groups)
    if args.md:
        tmp = Path(args.md).with_name(f".{Path(args.md).name}.tmp")
        tmp.write_text(markdown)
        os.replace(tmp, args.md)
    if args.html:
        from .core.scenario import make_scenario
        from .trial import run_trial

        report = _viz("report")
        results = [run_trial(make_scenario(suite, seed), planner=planner, sim="kinematic")
                   for planner, suite, seed in replays]
        print(report.write_html_report(path, args.html, replay_results=results))
    return EXIT_OK


def _replay_specs(items: list[str]) -> list[tuple[str, str, int]]:
    """PLANNER:SUITE:SEED strings, validated (default: boundary-following on seed 0)."""
    from .core.scenario import SUITES
    from .planners import planner_class

    out = []
    for item in items or ["boundary-following:seed:0"]:
        parts = item.split(":")
        if len(parts) != 3 or not parts[2].isdigit():
            raise InputError("--replay", f"expected PLANNER:SUITE:SEED, got {item!r}")
        planner_class(parts[0])
        if parts[1] not in SUITES:
            raise InputError("--replay", f"unknown suite {parts[1]!r}; use one of {sorted(SUITES)}")
        out.append((parts[0], parts[1], int(parts[2])))
    return out


def cmd_video(args: argparse.Namespace) -> int:
    from .trial import run_trial

    camera, encode, video = _viz("camera"), _viz("encode"), _viz("video")
    out = encode.check_video_path(args.out)             # a bad suffix is bad input before any work
    if not args.fps > 0:
        raise InputError("--fps", f"must be > 0, got {args.fps}")
    if args.hold < 0:
        raise InputError("--hold", f"must be >= 0 [s], got {args.hold}")
    result = run_trial(_scenario(args), planner=args.planner, sim=args.sim, controller=args.controller,
                       planner_params=_planner_params(args), controller_params=_controller_params(args),
                       noise=args.noise, seed=args.seed)
    info = video.render_trial_video(result, out, fps=args.fps, width=args.width, height=args.height,
                                    camera=camera.camera_preset(args.camera), gif=args.gif, hold_s=args.hold)
    print(result.summary_line())
    for made in (info, info.gif):
        if made is not None:
            print(f"{made.path}: {made.frames} frames, {made.width_px}x{made.height_px} at {made.fps:g} fps, "
                  f"rendered in {made.wall_time_s:.1f} s")
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    path = Path(args.path)
    if not path.exists():
        raise InputError("PATH", f"{path} does not exist")
    plots = _viz("plots")
    out = _check_out_dir(args.out) if args.out else (
        path / "plots" if path.is_dir() else path.with_name(path.stem + "-plots"))
    for made in plots.plot_path(path, out):
        print(made)
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="armbug", description="Reactive obstacle avoidance on a simulated KUKA iiwa.")
    from . import __version__
    from .core.scenario import SUITES

    parser.add_argument("--version", action="version", version=f"armbug {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run one trial")
    _add_trial_options(run)
    run.add_argument("--out", metavar="DIR", help="write scenario.json, trajectory.npz, result.json here")
    run.add_argument("--gui", action="store_true", help="PyBullet GUI with the live debug drawing")
    run.add_argument("--json", action="store_true", help="print the result JSON instead of a summary")
    run.set_defaults(func=cmd_run)

    scen = sub.add_parser("scenario", help="print a scenario's JSON")
    scen.add_argument("--suite", choices=list(SUITES), default="seed")
    scen.add_argument("--seed", type=_non_negative_int, default=0)
    scen.set_defaults(func=cmd_scenario)

    bench = sub.add_parser("bench", help="the write-up's experiment for every planner")
    bench.add_argument("--planners", default="go-to-goal,potential-field,boundary-following",
                       help="comma-separated planner names")
    bench.add_argument("--trials", type=_non_negative_int, default=50, help="seed-suite trials per planner")
    bench.add_argument("--wide", type=_non_negative_int, default=10, help="wide-suite trials per planner")
    bench.add_argument("--suite", choices=list(SUITES), default=None,
                       help="instead of seed + wide: --trials trials of this suite")
    bench.add_argument("--workers", type=_positive_int, default=None, help="processes (default: all cores)")
    bench.add_argument("--out", metavar="DIR", help="write results.csv and summary.json here")
    from .robots import SIM_MODES

    bench.add_argument("--sim", choices=list(SIM_MODES), default="dynamic")
    _add_controller_options(bench)
    bench.add_argument("--noise", type=_finite_float, default=0.0, metavar="SIGMA")
    bench.add_argument("--tangent", choices=["seed", "goal", "up"])
    bench.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                       help="boundary-following parameter (repeatable)")
    bench.set_defaults(func=cmd_bench)

    sweep = sub.add_parser("sweep", help="a grid of trials into a results store (resumable)")
    sweep.add_argument("config", metavar="CONFIG.toml")
    sweep.add_argument("--store", metavar="PATH", help="SQLite results store (default: CONFIG.sqlite)")
    sweep.add_argument("--workers", type=_positive_int, default=None, help="local processes (default: all cores)")
    sweep.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster instead")
    sweep.add_argument("--max-trials", type=_positive_int, default=None, help="refuse larger grids")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)

    export = sub.add_parser("export", help="a results store as CSV or Parquet, one row per trial")
    export.add_argument("store", metavar="STORE")
    export.add_argument("--csv", metavar="FILE")
    export.add_argument("--parquet", metavar="FILE")
    export.set_defaults(func=cmd_export)

    report = sub.add_parser("report", help="tables of a results store or bench folder; --html page")
    report.add_argument("store", metavar="STORE|BENCH_DIR")
    report.add_argument("--md", metavar="FILE", help="also write the table as Markdown")
    report.add_argument("--html", metavar="FILE", help="a self-contained page: tables, plots, 3-D replays")
    report.add_argument("--replay", action="append", default=[], metavar="PLANNER:SUITE:SEED",
                        help="a trial to replay in 3-D in the HTML page (repeatable)")
    report.set_defaults(func=cmd_report)

    video = sub.add_parser("video", help="render a trial headless to MP4 or GIF with the debug drawing")
    _add_trial_options(video)
    video.add_argument("--out", required=True, metavar="FILE.mp4|FILE.gif")
    video.add_argument("--gif", action="store_true", help="with an .mp4: also a small GIF beside it")
    video.add_argument("--fps", type=_finite_float, default=30.0)
    video.add_argument("--width", type=_positive_int, default=640, help="pixels")
    video.add_argument("--height", type=_positive_int, default=480, help="pixels")
    video.add_argument("--camera", choices=["side", "oblique", "top", "wide"], default="side")
    video.add_argument("--hold", type=_finite_float, default=0.0, metavar="SECONDS",
                       help="repeat the last frame this long")
    video.set_defaults(func=cmd_video)

    plot = sub.add_parser("plot", help="PNG and SVG plots of a run folder, bench folder or store")
    plot.add_argument("path", metavar="RUN_DIR|BENCH_DIR|STORE")
    plot.add_argument("--out", metavar="DIR")
    plot.set_defaults(func=cmd_plot)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except InputError as exc:
        print(f"armbug {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("armbug: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the CLI's last line of defence
        if os.environ.get("ARMBUG_DEBUG"):
            raise
        print(f"armbug {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(set ARMBUG_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
