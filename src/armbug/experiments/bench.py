"""`armbug bench`: the write-up's experiment, every planner on N seed + M wide scenarios.

A preset of sweep: the trials are TrialSpecs (core.config), run by experiments.executor (the
sweep's executor), summarised by experiments.summary (the report's statistics). With an output
folder: results.csv, summary.json, a results store results.sqlite (for `report`, `plot`,
`--replay`) and each trial's trajectory in trajectories/<key>.npz.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from ..core.config import TrialConfig, TrialSpec
from ..core.validate import commit_files
from .executor import DEFAULT_TRIAL_TIMEOUT_S, TrialFunction, execute_specs, run_armbug_trial
from .progress import TrialProgress
from .store import CONFIG_COLUMNS, ResultsStore, spec_columns, write_csv_file
from .summary import BENCH_HEADER, bench_cells, group_rows, markdown, with_metrics

METRIC_COLUMNS = ("time", "path_length", "shortest_path", "path_ratio", "time_ratio", "min_clearance_ee",
                  "min_clearance_arm", "mode_switches", "max_joint_speed_ratio", "min_joint_limit_margin",
                  "longest_stall", "final_error", "min_clearance_body")
EFFORT_COLUMNS = ("effort_torque", "effort_dynamic", "energy", "effort_accel", "jerk_ee", "max_torque_ratio",
                  "tracking_error", "saturated_steps")
"""The effort metrics of DESIGN.md's "Actuation and effort" (core.metrics.effort_metrics)."""
SUPERVISION_COLUMNS = ("straight_ratio", "ee_link_clearance", "fallback_count", "fallback_time", "planning_time")
"""Issue 13's columns: path over the straight line, the EE link's clearance [m], and the
arm-aware supervisor's fallbacks (count, tracked time [s], planning wall time [s])."""
ARM_COLUMNS = ("robot_name", "robot_urdf", "robot_dof", "min_self_clearance", "final_orientation_error_deg")
"""Issue 23's columns: the robot that ran, its URDF and joint count (result.json's robot object,
flattened; the `robot` column is the configured one, e.g. auto), its non-adjacent links'
closest approach [m] and a pose target's final error [deg]."""
CSV_COLUMNS: tuple[str, ...] = (
    "planner", "controller", "sim", "suite", "seed", "status", *METRIC_COLUMNS, *EFFORT_COLUMNS,
    *SUPERVISION_COLUMNS, *ARM_COLUMNS, "wall_time", "key",
    *(c for c in CONFIG_COLUMNS if c not in ("planner", "controller", "sim", "suite", "seed")), "params", "error")
"""results.csv: the columns of the write-up's table first (as before), then the key and the rest of the config."""
STORE_NAME = "results.sqlite"
TRAJECTORY_DIR = "trajectories"
BENCH_FILES = ("results.csv", "summary.json", STORE_NAME)
"""The files `bench --out DIR` writes into DIR (besides TRAJECTORY_DIR/)."""
TABLE_HEADER = BENCH_HEADER


def bench_specs(planners: Iterable[str], trials_per_suite: dict[str, int], config: TrialConfig,
                params_by_planner: dict[str, dict[str, Any]] | None = None) -> list[TrialSpec]:
    """Every (planner, suite, seed) of the benchmark: seeds 0..N-1 of each suite.

    `config` gives controller, sim, noise and time limits; `params_by_planner` each planner's
    parameters."""
    params_by_planner = params_by_planner or {}
    specs = []
    for planner in planners:
        cfg = replace(config, planner=planner, planner_params=dict(params_by_planner.get(planner, {})))
        for suite, count in trials_per_suite.items():
            specs += [TrialSpec(suite, seed, cfg) for seed in range(count)]
    return specs


def result_row(spec: TrialSpec, result: dict[str, Any]) -> dict[str, Any]:
    """One results.csv / summary row: the spec's columns, the status, every metric, wall time [s]."""
    row = with_metrics({"key": spec.key, **spec_columns(spec), "status": result["status"]}, result["metrics"])
    row["wall_time"] = result["wall_time"]
    row["error"] = result["error"]
    return row


class _BenchSink:
    """Collects rows in spec order; `flush` writes them into the bench's store, if any, in spec
    order (the trials run longest first) and in one transaction."""

    def __init__(self, specs: list[TrialSpec], store: ResultsStore | None, bar: TrialProgress) -> None:
        self.index = {spec.key: k for k, spec in enumerate(specs)}
        self.rows: list[dict[str, Any] | None] = [None] * len(specs)
        self.results: list[tuple[TrialSpec, dict[str, Any], int] | None] = [None] * len(specs)
        self.store, self.bar = store, bar

    def __call__(self, spec: TrialSpec, result: dict[str, Any], attempts: int) -> None:
        k = self.index[spec.key]
        self.rows[k] = result_row(spec, result)
        self.results[k] = (spec, result, attempts)
        self.bar.advance(result["status"] != "reached")

    def flush(self) -> None:
        """Write every arrived result into the store (also after an interruption)."""
        if self.store is not None:
            self.store.write_many([r for r in self.results if r is not None])


def run_bench(specs: list[TrialSpec], workers: int, out_dir: Path | None = None, progress: bool = True,
              trial_fn: TrialFunction = run_armbug_trial) -> list[dict[str, Any]]:
    """Run the bench's trials on `workers` processes; the rows in spec order. With `out_dir`, each
    result also goes into out_dir/results.sqlite and each trajectory into out_dir/trajectories/."""
    store = None
    if out_dir is not None:                       # a bad store is bad input before the progress bar
        store = ResultsStore(out_dir / STORE_NAME, out_dir / TRAJECTORY_DIR, field="--out")
    bar = TrialProgress("trials", len(specs), "not reached", progress)
    sink = _BenchSink(specs, store, bar)
    try:
        execute_specs(specs, sink, workers, None, DEFAULT_TRIAL_TIMEOUT_S,
                      store.trajectory_dir if store is not None else None, trial_fn, longest_first=True)
    finally:
        bar.close()
        if store is not None:
            try:
                sink.flush()
            finally:
                store.close()
    return [row for row in sink.rows if row is not None]


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary per configuration (experiments.summary.group_rows), in first-seen order."""
    return group_rows(rows)


def table_rows(summary: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """The terminal/Markdown table's cells, one tuple per group."""
    return bench_cells(summary)


def markdown_table(summary: list[dict[str, Any]]) -> str:
    """The bench table as Markdown (no trailing newline)."""
    return markdown(BENCH_HEADER, bench_cells(summary)).rstrip("\n")


def open_bench_store(out_dir: Path) -> ResultsStore:
    """The results store of an `armbug bench --out` folder (its trajectories in trajectories/)."""
    return ResultsStore.open_existing(out_dir / STORE_NAME, out_dir / TRAJECTORY_DIR)


def write_outputs(out_dir: Path, rows: list[dict[str, Any]], summary: list[dict[str, Any]],
                  meta: dict[str, Any]) -> None:
    """DIR/results.csv and DIR/summary.json, committed together (each to a temporary, then both renamed)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"meta": meta, "groups": summary}, indent=2)
    commit_files([(out_dir / "results.csv", partial(write_csv_file, rows, list(CSV_COLUMNS))),
                  (out_dir / "summary.json", lambda tmp: tmp.write_text(text, encoding="utf-8"))], "--out")
