"""`armbug bench`: the write-up's experiment for every planner (a preset of sweep)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from ..core.config import SCENARIO_OPTIONS
from ..core.errors import InputError
from ..core.validate import check_output_dir
from .common import EXIT_OK, add_config_options, config_from_args, non_negative_int, positive_int

DEFAULT_PLANNERS = "go-to-goal,potential-field,boundary-following"


def register(sub: Any) -> None:
    """Add the `bench` subcommand."""
    bench = sub.add_parser("bench", help="the write-up's experiment for every planner")
    bench.add_argument("--planners", default=DEFAULT_PLANNERS, help="comma-separated planner names")
    bench.add_argument("--trials", type=non_negative_int, default=50, help="seed-suite trials per planner")
    bench.add_argument("--wide", type=non_negative_int, default=10, help="wide-suite trials per planner")
    bench.add_argument("--suite", choices=list(SCENARIO_OPTIONS["suite"].choices), default=None,
                       help="instead of seed + wide: --trials trials of this suite")
    bench.add_argument("--workers", type=positive_int, default=None, help="processes (default: all cores)")
    bench.add_argument("--out", metavar="DIR", help="write results.csv, summary.json, results.sqlite and "
                                                    "trajectories/ here")
    bench.add_argument("--quiet", action="store_true", help="no progress bar")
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


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the bench, print its table; with --out, write its files."""
    from ..experiments.bench import bench_specs, run_bench, summarize, table_rows, write_outputs
    from ..experiments.summary import BENCH_HEADER, print_table
    from ..planners import planner_class

    planners = _planners(args.planners)
    config = config_from_args(args)
    params_by_planner = {"boundary-following": dict(config.planner_params)} if config.planner_params else {}
    for name, values in params_by_planner.items():
        planner_class(name).make_params(values)
    counts = {args.suite: args.trials} if args.suite else {"seed": args.trials, "wide": args.wide}
    specs = bench_specs(planners, counts, config, params_by_planner)
    if not specs:
        raise InputError("--trials", "with --wide 0 there is nothing to run")
    out_dir = check_output_dir(args.out)
    workers = args.workers or os.cpu_count() or 1
    rows = run_bench(specs, workers, out_dir, progress=not args.quiet)
    summary = summarize(rows)
    print_table("armbug bench", BENCH_HEADER, table_rows(summary))
    if out_dir is not None:
        meta = {"trials": args.trials, "wide": 0 if args.suite else args.wide, "suite": args.suite,
                "trials_per_suite": counts, "workers": workers, "planners": planners,
                "planner_params": params_by_planner, "cpu_count": os.cpu_count(),
                **{k: v for k, v in config.to_dict().items() if k not in ("planner", "planner_params")}}
        write_outputs(out_dir, rows, summary, meta)
    return EXIT_OK
