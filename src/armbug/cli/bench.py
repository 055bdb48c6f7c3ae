"""`armbug bench`: the write-up's experiment for every planner (a preset of sweep)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from ..core.config import PLANNER_NAMES, SCENARIO_OPTIONS
from ..core.errors import InputError
from ..core.validate import check_output_folder_files
from .common import (
    EXIT_OK,
    add_command_option,
    add_config_options,
    add_full,
    add_quiet,
    choices_metavar,
    config_from_args,
    remove_stale_plots,
    stop_on_signals,
)

DEFAULT_PLANNERS = "go-to-goal,potential-field,boundary-following"


def register(sub: Any) -> None:
    """Add the `bench` subcommand."""
    bench = sub.add_parser("bench", help="the write-up's experiment for every planner",
                            description="The write-up's experiment: every planner on N seed-suite and M wide-suite "
                                        "scenarios (its time: the timing table of docs/results/performance.md).")
    bench.add_argument("--planners", default=DEFAULT_PLANNERS, metavar="A,B,...",
                       help=f"comma-separated planner names, any of {', '.join(PLANNER_NAMES)} "
                            f"(default {DEFAULT_PLANNERS})")
    add_command_option(bench, "trials", 50)
    add_command_option(bench, "wide", 10)
    suites = list(SCENARIO_OPTIONS["suite"].choices)
    bench.add_argument("--suite", choices=suites, default=None, metavar=choices_metavar("suite", suites),
                       help=f"instead of seed + wide: --trials trials of this suite (one of {', '.join(suites)}; "
                            "default: seed + wide)")
    add_command_option(bench, "workers", None, "all cores")
    bench.add_argument("--out", metavar="DIR", help="write results.csv, summary.json, results.sqlite and "
                                                    "trajectories/ here (default: nowhere, the table only)")
    add_full(bench)
    add_quiet(bench)
    add_config_options(bench, skip={"planner"})
    bench.set_defaults(func=cmd_bench)


def _planners(text: str) -> list[str]:
    from ..planners import planner_class

    planners = [p.strip() for p in text.split(",") if p.strip()]
    if not planners:
        raise InputError("--planners", "names no planner")
    for name in planners:
        planner_class(name)
    return planners


def _params_by_planner(planners: list[str], params: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each planner parameter (--param, --tangent) for every benched planner that has one of
    that name (max_speed: all of them; fat_guard: boundary-following's kind), checked; a name
    none of them has is bad input."""
    from dataclasses import fields

    from ..planners import planner_class

    by_planner: dict[str, dict[str, Any]] = {}
    for name, value in params.items():
        owners = [p for p in planners if name in {f.name for f in fields(planner_class(p).Params)}]
        if not owners:
            raise InputError("--param", f"{name!r} is a parameter of none of the planners {', '.join(planners)}")
        for planner in owners:
            by_planner.setdefault(planner, {})[name] = value
    for planner, values in by_planner.items():
        planner_class(planner).make_params(values)
    return by_planner


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the bench, print its table; with --out, write its files."""
    from ..experiments.bench import BENCH_FILES, bench_specs, run_bench, summarize, write_outputs
    from ..experiments.executor import effective_workers
    from ..experiments.sweep_config import check_combinations
    from ..experiments.table_columns import BENCH_COLUMNS, PLANE_COLUMNS, make_table, planar_only, table_notes
    from ..experiments.tables import print_lines, terminal_width

    planners = _planners(args.planners)
    config = config_from_args(args)
    params_by_planner = _params_by_planner(planners, config.planner_params)
    counts = {args.suite: args.trials} if args.suite else {"seed": args.trials, "wide": args.wide}
    specs = bench_specs(planners, counts, config, params_by_planner)
    if not specs:
        raise InputError("--trials", "with --wide 0 there is nothing to run")
    check_combinations(specs)                     # e.g. --suite seed-2d --robot iiwa: before any trial
    out_dir = None if args.out is None else check_output_folder_files(args.out, BENCH_FILES, "--out")
    workers = effective_workers(args.workers, len(specs))
    with stop_on_signals():
        rows = run_bench(specs, workers, out_dir, progress=not args.quiet)
    summary = summarize(rows)
    more = (f"--full shows them; every figure is in {out_dir / 'summary.json'}" if out_dir is not None
            else "--full shows them; --out DIR writes every figure (results.csv, summary.json)")
    columns = PLANE_COLUMNS if planar_only(summary) else BENCH_COLUMNS     # 2-D: the robot that ran
    table = make_table("armbug bench", columns, summary, always=("planner", "suite"))
    print_lines(table.render(terminal_width(), full=args.full, more=more, notes=table_notes(summary)))
    if out_dir is not None:
        meta = {"trials": args.trials, "wide": 0 if args.suite else args.wide, "suite": args.suite,
                "trials_per_suite": counts, "workers": workers, "planners": planners,
                "planner_params": params_by_planner, "cpu_count": os.cpu_count(),
                **{k: v for k, v in config.to_dict().items() if k not in ("planner", "planner_params")}}
        write_outputs(out_dir, rows, summary, meta)
        remove_stale_plots(out_dir)
    return EXIT_OK
