"""The moving-workcell table: `armbug bench --suite workcell-moving` against the same seeds of the
static `clutter` suite (the same scenarios without their moving obstacles).

    armbug bench --suite workcell-moving --trials 50 --planners arm-aware,boundary-following \
        --controller qp --arm-clearance 0.05 --out MOVING
    armbug bench --suite clutter --trials 50 --planners arm-aware --controller qp \
        --arm-clearance 0.05 --out STATIC
    python benchmarks/workcell_table.py MOVING STATIC --arm-clearance 0.05

Prints a Markdown table, one row per planner: reached, collisions, stopped_safe, other stops,
the smallest link clearance over all trials [m] (true obstacle positions, every step), trials
whose every link kept clearance - 1 cm, replans (total, and trials with one), median time
stopped [s], median time [s] and, over the seeds both reach, the median ratio of the moving
scenario's time to the static one's (the static rows' planner: arm-aware unless it is there).
"""

from __future__ import annotations

import argparse
import csv
import json
import sqlite3
import statistics
from collections import Counter
from pathlib import Path

TOLERANCE_M = 0.01


def _rows(folder: Path) -> list[dict[str, str]]:
    """The bench's trials: results.csv's columns with every metric of the store (results.sqlite),
    as strings."""
    with (folder / "results.csv").open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    store = sqlite3.connect(f"file:{folder / 'results.sqlite'}?mode=ro", uri=True)
    try:
        metrics = {key: json.loads(text) for key, text in store.execute("select key, metrics from trials")}
    finally:
        store.close()
    for row in rows:
        row.update({k: str(v) for k, v in metrics.get(row["key"], {}).items() if k not in row})
    return rows


def _float(value: str) -> float | None:
    return None if value in ("", "None", "nan") else float(value)


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("moving", type=Path)
    parser.add_argument("static", type=Path)
    parser.add_argument("--arm-clearance", type=float, default=0.05)
    args = parser.parse_args()
    moving, static = _rows(args.moving), _rows(args.static)
    static_time = {(r["planner"], r["seed"]): float(r["time"]) for r in static if r["status"] == "reached"}
    static_planners = {r["planner"] for r in static}
    print("| planner | reached | collisions | stopped_safe | other | min arm clr [m] | trials >= D - 1 cm "
          "| replans (trials) | median time stopped [s] | median time [s] | median time / static |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for planner in sorted({r["planner"] for r in moving}):
        rows = [r for r in moving if r["planner"] == planner]
        status = Counter(r["status"] for r in rows)
        other = {k: v for k, v in status.items() if k not in ("reached", "collision", "stopped_safe")}
        clearances = [c for c in (_float(r["min_clearance_arm"]) for r in rows) if c is not None]
        kept = sum(c >= args.arm_clearance - TOLERANCE_M for c in clearances)
        replans = [int(float(r["replans"])) for r in rows if _float(r.get("replans", "")) is not None]
        stopped = [float(r["time_stopped"]) for r in rows if _float(r.get("time_stopped", "")) is not None]
        times = [float(r["time"]) for r in rows if r["status"] == "reached"]
        reference = planner if planner in static_planners else "arm-aware"
        ratios = [float(r["time"]) / static_time[(reference, r["seed"])] for r in rows
                  if r["status"] == "reached" and (reference, r["seed"]) in static_time]
        replan_text = f"{sum(replans)} ({sum(x > 0 for x in replans)})" if replans else "n/a"
        other_text = ", ".join(f"{k} {v}" for k, v in sorted(other.items())) or "-"
        print(f"| {planner} | {status['reached']}/{len(rows)} | {status['collision']} | {status['stopped_safe']} "
              f"| {other_text} | {min(clearances):.3f} | {kept}/{len(rows)} | {replan_text} "
              f"| {_median(stopped):.2f} | {statistics.median(times) if times else float('nan'):.2f} "
              f"| {statistics.median(ratios) if ratios else float('nan'):.2f} ({len(ratios)} seeds) |")


if __name__ == "__main__":
    main()
