"""The clutter table of docs/results/clutter.md: every planner x dls/qp on clutter and clutter-hard.

    python benchmarks/clutter_table.py --out DIR [--trials 50] [--arm-clearance 0.05] [--workers 2]
        [--rows planner/controller/suite,...] [--table-only]

Runs `armbug bench --suite S --trials N --planners P --controller C --arm-clearance D` for
each row into DIR/<planner>_<controller>_<suite>/ (skipped when its results.csv exists), then
prints the markdown table from the results.csv files: reached, collisions, the smallest arm
and end-effector clearances [m], median path over the straight line (reached trials), median
time [s], how many trials ran the fallback, median planning wall time [s] of those, and the
statuses of the failures.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
from collections import Counter
from pathlib import Path

PLANNERS = ("go-to-goal", "potential-field", "boundary-following", "arm-aware", "rrt-connect")
CONTROLLERS = ("qp", "dls")
SUITES = ("clutter", "clutter-hard")


def run_row(out: Path, planner: str, controller: str, suite: str, trials: int, clearance: float, workers: int) -> Path:
    """The row's bench directory, run if its results.csv is missing."""
    folder = out / f"{planner}_{controller}_{suite}"
    if not (folder / "results.csv").exists():
        subprocess.run([sys.executable, "-m", "armbug.cli", "bench", "--suite", suite, "--trials", str(trials),
                        "--planners", planner, "--controller", controller, "--arm-clearance", str(clearance),
                        "--workers", str(workers), "--quiet", "--out", str(folder)], check=True,
                       stdout=subprocess.DEVNULL)
    return folder


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.3f}" if values else "n/a"


def table_row(folder: Path) -> str:
    """One markdown row from a bench directory's results.csv."""
    rows = list(csv.DictReader((folder / "results.csv").open()))
    planner, controller, suite = folder.name.split("_")
    reached = [r for r in rows if r["status"] == "reached"]
    fallback = [r for r in rows if r["fallback_count"] not in ("", "0")]
    planning = [float(r["planning_time"]) for r in rows if r["planning_time"] not in ("", "0.0")
                and float(r["planning_time"]) > 0.0]
    failures = Counter(r["status"] for r in rows if r["status"] != "reached")
    arm = [float(r["min_clearance_arm"]) for r in rows if r["min_clearance_arm"]]
    cells = [planner, controller, suite, f"{len(reached)}/{len(rows)}",
             str(sum(r["status"] == "collision" for r in rows)),
             f"{min(arm):.3f}" if arm else "n/a",
             f"{min(float(r['min_clearance_ee']) for r in rows if r['min_clearance_ee']):.3f}",
             _median([float(r["straight_ratio"]) for r in reached]), _median([float(r["time"]) for r in reached]),
             str(len(fallback)), _median(planning), ", ".join(f"{k} {v}" for k, v in sorted(failures.items())) or "-"]
    return "| " + " | ".join(cells) + " |"


HEADER = ("| planner | controller | suite | reached | collisions | min arm clr [m] | min EE clr [m] | "
          "median path / straight | median time [s] | fallback trials | median planning [s] | failures |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    """Run the missing rows, print the table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--trials", type=int, default=50)
    p.add_argument("--arm-clearance", type=float, default=0.05)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--rows", default="", help="planner/controller/suite,... (default: every combination)")
    p.add_argument("--table-only", action="store_true", help="only print the table of the rows already run")
    args = p.parse_args()
    combos = ([tuple(r.split("/")) for r in args.rows.split(",")] if args.rows else
              [(pl, c, s) for s in SUITES for c in CONTROLLERS for pl in PLANNERS])
    lines = [HEADER]
    for planner, controller, suite in combos:
        folder = args.out / f"{planner}_{controller}_{suite}"
        if not args.table_only:
            run_row(args.out, planner, controller, suite, args.trials, args.arm_clearance, args.workers)
        if (folder / "results.csv").exists():
            lines.append(table_row(folder))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
