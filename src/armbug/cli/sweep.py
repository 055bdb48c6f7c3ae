"""`armbug sweep CONFIG.toml` (a grid into a results store) and `armbug export STORE`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from .common import EXIT_OK, positive_int


def register(sub: Any) -> None:
    """Add the `sweep` and `export` subcommands."""
    sweep = sub.add_parser("sweep", help="a grid of trials into a results store (resumable)")
    sweep.add_argument("config", metavar="CONFIG.toml")
    sweep.add_argument("--store", metavar="PATH", help="SQLite results store (default: CONFIG.sqlite)")
    sweep.add_argument("--workers", type=positive_int, default=None, help="local processes (default: all cores)")
    sweep.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster instead")
    sweep.add_argument("--max-trials", type=positive_int, default=None, help="refuse larger grids")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)

    export = sub.add_parser("export", help="a results store as CSV or Parquet, one row per trial")
    export.add_argument("store", metavar="STORE")
    export.add_argument("--csv", metavar="FILE")
    export.add_argument("--parquet", metavar="FILE")
    export.set_defaults(func=cmd_export)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Validate the grid, then run what the store lacks."""
    from ..experiments.store import ResultsStore
    from ..experiments.sweep import run_sweep
    from ..experiments.sweep_config import load_sweep_config

    config = load_sweep_config(args.config, max_trials=args.max_trials)   # validated before anything runs
    store_path = Path(args.store) if args.store else Path(args.config).with_suffix(".sqlite")
    with ResultsStore(store_path) as store:
        summary = run_sweep(list(config.specs), store, workers=args.workers, scheduler=args.scheduler,
                            timeout_s=config.trial_timeout, save_trajectories=config.save_trajectories,
                            progress=not args.quiet)
    print(summary.line(store_path))
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    """The store as CSV and/or Parquet."""
    from ..experiments.store import ResultsStore, export_csv, export_parquet

    if not args.csv and not args.parquet:
        raise InputError("export", "name an output: --csv FILE and/or --parquet FILE")
    with ResultsStore.open_existing(args.store) as store:
        if args.csv:
            print(f"{export_csv(store, args.csv)} rows -> {args.csv}")
        if args.parquet:
            print(f"{export_parquet(store, args.parquet)} rows -> {args.parquet}")
    return EXIT_OK
