"""`armbug bench`: the write-up's experiment, every planner on N seed + M wide scenarios.

Trials run in worker processes (each with its own PyBullet client); the table groups them by
planner and suite.
"""

from __future__ import annotations

import csv
import json
import math
import os
import statistics
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..core.scenario import make_scenario
from ..trial import STATUSES, TrialConfig, run_trial_config

CSV_COLUMNS = ("planner", "controller", "sim", "suite", "seed", "status", "time", "path_length",
               "shortest_path", "path_ratio", "time_ratio", "min_clearance_ee", "min_clearance_arm",
               "mode_switches", "max_joint_speed_ratio", "min_joint_limit_margin", "longest_stall",
               "final_error", "wall_time")


@dataclass(frozen=True)
class BenchJob:
    suite: str
    seed: int
    config: TrialConfig


def bench_jobs(planners: Iterable[str], trials_per_suite: dict[str, int], config: TrialConfig,
               params_by_planner: dict[str, dict[str, Any]] | None = None) -> list[BenchJob]:
    """Every (planner, suite, seed) of the benchmark: seeds 0..N-1 of each suite.

    `config` gives controller, sim, noise and time limit; `params_by_planner` each planner's
    parameters."""
    params_by_planner = params_by_planner or {}
    jobs = []
    for planner in planners:
        cfg = replace(config, planner=planner, planner_params=params_by_planner.get(planner, {}))
        for suite, count in trials_per_suite.items():
            jobs += [BenchJob(suite, s, cfg) for s in range(count)]
    return jobs


def run_job(job: BenchJob) -> dict[str, Any]:
    """One benchmark row (runs in a worker process)."""
    import time

    start = time.perf_counter()
    result = run_trial_config(make_scenario(job.suite, job.seed), job.config)
    row = {"planner": job.config.planner, "controller": job.config.controller, "sim": job.config.sim,
           "suite": job.suite, "seed": job.seed, "status": result.status}
    row.update({k: result.metrics.get(k) for k in CSV_COLUMNS if k in result.metrics})
    row["wall_time"] = time.perf_counter() - start
    return row


def run_jobs(jobs: list[BenchJob], workers: int) -> Iterator[dict[str, Any]]:
    """Rows as they finish (in job order), in `workers` processes (1: in this process)."""
    if workers <= 1:
        yield from map(run_job, jobs)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        yield from pool.map(run_job, jobs, chunksize=1)


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary per (planner, suite), in first-seen order."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["planner"], row["suite"]), []).append(row)
    out = []
    for (planner, suite), rs in groups.items():
        ratios = [r["path_ratio"] for r in rs if r["status"] == "reached" and r["path_ratio"] is not None]
        times = [r["time"] for r in rs if r["status"] == "reached"]
        arm = [r["min_clearance_arm"] for r in rs if r["min_clearance_arm"] is not None]
        speed = [r["max_joint_speed_ratio"] for r in rs if r["max_joint_speed_ratio"] is not None]
        time_ratios = [r["time_ratio"] for r in rs if r["status"] == "reached" and r["time_ratio"] is not None]
        margins = [r["min_joint_limit_margin"] for r in rs if r["min_joint_limit_margin"] is not None]
        entry = {"planner": planner, "suite": suite, "sim": rs[0]["sim"], "trials": len(rs)}
        entry.update({status: sum(r["status"] == status for r in rs) for status in STATUSES})
        entry.update({
            "min_clearance_ee": min(r["min_clearance_ee"] for r in rs),
            "min_clearance_arm": min(arm) if arm else None,
            "median_path_ratio": _median(ratios) if ratios else None,
            "worst_path_ratio": max(ratios) if ratios else None,
            "median_time": _median(times) if times else None,
            "median_time_ratio": _median(time_ratios) if time_ratios else None,
            "max_joint_speed_ratio": max(speed) if speed else None,
            "min_joint_limit_margin": min(margins) if margins else None,
            "median_longest_stall": _median([r["longest_stall"] for r in rs]),
            "max_longest_stall": max(r["longest_stall"] for r in rs),
        })
        out.append(entry)
    return out


def write_outputs(out_dir: Path, rows: list[dict[str, Any]], summary: list[dict[str, Any]],
                  meta: dict[str, Any]) -> None:
    """DIR/results.csv and DIR/summary.json, each written whole (temp file, then rename)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp_csv = out_dir / ".results.csv.tmp"
    with tmp_csv.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    tmp_json = out_dir / ".summary.json.tmp"
    tmp_json.write_text(json.dumps({"meta": meta, "groups": summary}, indent=2))
    os.replace(tmp_csv, out_dir / "results.csv")
    os.replace(tmp_json, out_dir / "summary.json")


def _fmt(value: Any, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return format(value, spec)


TABLE_HEADER = ("planner", "suite", "reached", "deadlock", "timeout", "collision", "min EE clr [m]",
                "min arm clr [m]", "median path ratio", "worst path ratio", "median time [s]",
                "median time / min time", "peak qd / limit")


def table_rows(summary: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """The terminal/Markdown table's cells, one tuple per group."""
    return [(g["planner"], g["suite"], f"{g['reached']}/{g['trials']}", str(g["deadlock"]),
             str(g["timeout"]), str(g["collision"]), _fmt(g["min_clearance_ee"], ".3f"),
             _fmt(g["min_clearance_arm"], ".3f"), _fmt(g["median_path_ratio"], ".3f"),
             _fmt(g["worst_path_ratio"], ".3f"), _fmt(g["median_time"], ".2f"),
             _fmt(g["median_time_ratio"], ".2f"), _fmt(g["max_joint_speed_ratio"], ".3f")) for g in summary]


def markdown_table(summary: list[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(TABLE_HEADER) + " |", "|" + "---|" * len(TABLE_HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in table_rows(summary)]
    return "\n".join(lines)
