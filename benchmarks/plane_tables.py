"""The tables of docs/results/plane.md from the folders benchmarks/plane_bench.sh wrote.

    python benchmarks/plane_tables.py OUT_DIR            # markdown tables and the failures, on stdout

Reads each folder's results.sqlite (every metric of every trial, including
`min_clearance_body`); prints one table per robot, then every trial of boundary-following and
bug2 that did not reach its target, with its status.
"""

from __future__ import annotations

import json
import sqlite3
import statistics
import sys
from pathlib import Path
from typing import Any

STATUS_COLUMNS = ("reached", "loop", "deadlock", "timeout", "collision")
PLANNER_ORDER = ("go-to-goal", "potential-field", "boundary-following", "bug2")


def _rows(folder: Path) -> list[dict[str, Any]]:
    with sqlite3.connect(folder / "results.sqlite") as db:
        cursor = db.execute("SELECT planner, sim, suite, seed, status, metrics FROM trials")
        return [{"planner": p, "sim": sim, "suite": su, "seed": seed, "status": st, **json.loads(m)}
                for p, sim, su, seed, st, m in cursor]


def _fmt(value: float | None, spec: str = ".3f") -> str:
    return "n/a" if value is None else format(value, spec)


def _quantile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def table(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown lines: one row per (suite, planner)."""
    header = ["suite", "planner", "n", *STATUS_COLUMNS, "min x clr [m]", "min body clr [m]",
              "body contacts", "path ratio p50", "p90", "worst"]
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    keys = sorted({(r["suite"], r["planner"]) for r in rows},
                  key=lambda k: (k[0], PLANNER_ORDER.index(k[1]) if k[1] in PLANNER_ORDER else 99))
    for suite, planner in keys:
        group = [r for r in rows if r["suite"] == suite and r["planner"] == planner]
        ratios = [r["path_ratio"] for r in group if r["status"] == "reached" and r["path_ratio"] is not None]
        body = [r["min_clearance_body"] for r in group if r.get("min_clearance_body") is not None]
        cells = [suite, planner, str(len(group)), *(str(sum(r["status"] == s for r in group)) for s in STATUS_COLUMNS),
                 _fmt(min(r["min_clearance_ee"] for r in group)), _fmt(min(body) if body else None),
                 str(sum(b <= 0.0 for b in body)), _fmt(statistics.median(ratios) if ratios else None),
                 _fmt(_quantile(ratios, 0.9)), _fmt(max(ratios) if ratios else None)]
        out.append("| " + " | ".join(cells) + " |")
    return out


def main(out_dir: str) -> None:
    """Print the tables and the failures of the bug planners."""
    folders = sorted(p for p in Path(out_dir).iterdir() if (p / "results.sqlite").is_file())
    for robot in ("point", "husky"):
        rows = [r for f in folders if f.name.startswith(robot) for r in _rows(f)]
        if rows:
            print(f"\n### {robot}\n")
            print("\n".join(table(rows)))
    print("\n### failures of boundary-following and bug2\n")
    for folder in folders:
        for r in _rows(folder):
            if r["planner"] in ("boundary-following", "bug2") and r["status"] != "reached":
                print(f"- {folder.name} {r['planner']} seed {r['seed']}: {r['status']} at {r['time']:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "plane-bench")
