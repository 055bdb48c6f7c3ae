"""The moving workcell against the peers: armbug's bench trials and the peer runners' runs on the
same exported scenarios (compare.py's scenarios.json: armbug's start configuration and every
moving obstacle's trajectory), one Markdown table.

    armbug bench --suite workcell-moving --trials 50 --planners arm-aware --controller qp \
        --arm-clearance 0.05 --out MOVING
    python benchmarks/peers/compare.py custom --peer mink --suite workcell-moving --seeds 0:10 \
        --planner arm-aware --controller qp --sim dynamic --arm-clearance 0.05 --out PEERS
    python benchmarks/peers/neo_runner.py PEERS/<row>/scenarios.json --link-clearance 0.05 --out neo.json
    python benchmarks/peers/workcell_peers.py --bench MOVING --peer mink=PEERS/<row>/mink.json \
        --peer neo=neo.json --arm-clearance 0.05

Per row, over the seeds the peers ran: runs, reached, collisions (armbug: the trial's status; a
peer: a run with a link inside an obstacle, min link clearance < 0 -- the runners do not stop
on contact), the other outcomes, the smallest link clearance [m] (armbug: at the obstacles' true
positions, every step), runs whose every link kept D - 1 cm, the median time to reach [s], and
on the seeds both armbug and the row reached, their median times to reach [s].
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from collections import Counter
from pathlib import Path

TOLERANCE_M = 0.01
"""The issue's bar: every link >= D - this [m]."""


def armbug_runs(bench: Path) -> dict[int, dict]:
    """seed -> {status, time, min_link} of a bench's results.csv (the arm-aware rows; min_link NaN for a
    trial without metrics, e.g. an `error` past the bench's wall-clock limit)."""
    with (bench / "results.csv").open(newline="", encoding="utf-8") as handle:
        rows = [r for r in csv.DictReader(handle) if r["planner"] == "arm-aware"]
    return {int(r["seed"]): {"status": r["status"], "time": float(r["time"]) if r["status"] == "reached" else None,
                             "min_link": float(r["min_clearance_arm"] or "nan")} for r in rows}


def peer_runs(path: Path) -> dict[int, dict]:
    """seed -> {status, time, min_link} of a peer runner's JSON (a link inside an obstacle, min_link < 0,
    is counted as a collision in the table whatever the runner's status)."""
    runs = json.loads(path.read_text())["runs"]
    out = {}
    for r in runs:
        out[int(r["seed"])] = {"status": r["status"], "time": r["time"] if r["reached"] else None,
                               "min_link": r["min_link_clearance"], "reached": r["reached"]}
    return out


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.2f}" if values else "n/a"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--bench", type=Path, required=True, help="armbug bench --out folder")
    parser.add_argument("--peer", action="append", default=[], help="NAME=runner JSON (repeatable)")
    parser.add_argument("--arm-clearance", type=float, default=0.05)
    args = parser.parse_args()
    peers = {name: peer_runs(Path(path)) for name, path in (p.split("=", 1) for p in args.peer)}
    seeds = sorted(set.union(*(set(p) for p in peers.values()))) if peers else []
    ours = armbug_runs(args.bench)
    rows = {"armbug arm-aware/qp": {s: ours[s] for s in seeds if s in ours}, **peers}
    print(f"Seeds {seeds[0]}-{seeds[-1]}.\n" if seeds else "")
    print("| who | runs | reached | collisions | other | min link clr [m] | runs >= D - 1 cm | median time [s] "
          "| seeds armbug and it reach: median time armbug / it [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, runs in rows.items():
        status = Counter(r["status"] for r in runs.values())
        reached = sum(r["time"] is not None for r in runs.values())
        collisions = sum(r["status"] == "collision" or r["min_link"] < 0.0 for r in runs.values())
        other = ", ".join(f"{k} {v}" for k, v in sorted(status.items()) if k not in ("reached", "collision")) or "-"
        kept = sum(r["min_link"] >= args.arm_clearance - TOLERANCE_M for r in runs.values())
        times = [r["time"] for r in runs.values() if r["time"] is not None]
        both = [s for s in runs if runs[s]["time"] is not None and s in ours and ours[s]["time"] is not None]
        pair = (f"{len(both)}: {_median([ours[s]['time'] for s in both])} / {_median([runs[s]['time'] for s in both])}"
                if both else "0")
        measured = [r["min_link"] for r in runs.values() if not math.isnan(r["min_link"])]
        print(f"| {name} | {len(runs)} | {reached}/{len(runs)} | {collisions} | {other} "
              f"| {min(measured):.3f} | {kept}/{len(runs)} | {_median(times)} "
              f"| {pair} |")


if __name__ == "__main__":
    main()
