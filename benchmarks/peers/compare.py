"""armbug against a peer (mink, NEO) on the same scenarios, from a clean clone: one command per table.

    python benchmarks/peers/compare.py mink-clutter --out OUT     # the README's mink comparison
    python benchmarks/peers/compare.py neo-seed --out OUT         # docs/results/bench.md's NEO line
    python benchmarks/peers/compare.py mink-seed --out OUT
    python benchmarks/peers/compare.py custom --peer mink|neo --suite S --seeds F:N [--planner P]
        [--controller C] [--sim SIM] [--arm-clearance D] [--robot R --peer-arg=--urdf=... --peer-arg=--ee-link=...]
        --out OUT

Per row of a table: (1) armbug's trials through `armbug sweep` (trajectories saved) into
OUT/<row>/results.sqlite, skipped when the store is complete; (2) the row's scenarios exported
with `armbug scenario --suite S --seed N`, each with the start configuration armbug's trial
began in (q[0] of its trajectory: both start alike) and, for a moving obstacle, its trajectory
as armbug moves it (`obstacle_trajectories`: the centre at every peer control step, from
`Obstacle.position_at`; the runners check their own reading of `path`/`sweep`/`velocity`
against it on load, so they move the obstacles identically), into OUT/<row>/scenarios.json; (3) the
peer runner (benchmarks/peers/<peer>_runner.py, `--peer-python`: a separate environment with
benchmarks/peers/requirements.txt) on that file into OUT/<row>/<peer>.json; (4) the table:
reached, smallest EE and link clearances [m], and on the seeds both reach the median path
ratio (one point or ball: over the analytic shortest path; else over the straight line) and
time ratio. Everything is recomputed from the files, so a finished OUT prints again at once
(trials stored as `error`, e.g. past the sweep's wall-clock limit on a loaded machine, are kept:
delete the row's store to rerun them).
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PEER_DT_S = 1.0 / 240.0
"""The peers' control period [s] (peer_task.DT_S): the exported trajectories' sample spacing."""
PEER_MAX_TIME_S = 30.0
"""The peers' run length [s] (peer_task.MAX_TIME_S): the exported trajectories' extent."""


@dataclass(frozen=True)
class Row:
    """One comparison: armbug's planner/controller/sim on suite seeds [first, first+count) against a peer."""

    peer: str
    suite: str
    first: int
    count: int
    planner: str = "boundary-following"
    controller: str = "dls"
    sim: str = "kinematic"
    arm_clearance: float | None = None
    link_clearance: float = 0.05
    peer_args: tuple[str, ...] = ()
    robot: str | None = None
    """armbug's --robot (the sweep's `robots`, `armbug scenario --robot`); None: the default arm."""

    @property
    def name(self) -> str:
        arm = f"{self.robot}_" if self.robot else ""
        return (f"{self.peer}_{arm}{self.planner}_{self.controller}_{self.sim}_{self.suite}_"
                f"{self.first}-{self.first + self.count - 1}")


CLUTTER = Row("mink", "clutter", 0, 50, planner="arm-aware", controller="qp", sim="dynamic", arm_clearance=0.05,
              link_clearance=0.05)
TABLES: dict[str, tuple[Row, ...]] = {
    # the README: arm-aware/qp at D = 5 cm against mink with its links 5 cm clear, seeds 0-49 and unseen 50-99
    "mink-clutter": (CLUTTER, replace(CLUTTER, first=50)),
    # bench.md: boundary-following (kinematic, DLS: the end effector keeps d_min) against NEO on the seed suite
    # (10 seeds: rtb's NEO costs ~20 ms a step in Python, ~5 s of CPU a run)
    "neo-seed": (Row("neo", "seed", 0, 10, link_clearance=0.01),),
    "mink-seed": (Row("mink", "seed", 0, 50, link_clearance=0.01),),
}


def run_armbug(row: Row, folder: Path, workers: int) -> Path:
    """armbug's trials of the row into folder/results.sqlite (trajectories saved); the store."""
    store = folder / "results.sqlite"
    folder.mkdir(parents=True, exist_ok=True)
    config = folder / "sweep.toml"
    config.write_text(f'[grid]\nplanners = ["{row.planner}"]\ncontrollers = ["{row.controller}"]\n'
                      f'sims = ["{row.sim}"]\nsuites = ["{row.suite}"]\n'
                      + (f'robots = ["{row.robot}"]\n' if row.robot else "")
                      + f'seeds = {{ start = {row.first}, count = {row.count} }}\n'
                      + (f'[params]\n"qp.arm_clearance" = [{row.arm_clearance}]\n' if row.arm_clearance is not None
                         else "")
                      + "[sweep]\nsave_trajectories = true\n")
    subprocess.run([sys.executable, "-m", "armbug.cli", "sweep", str(config), "--store", str(store), "--workers",
                    str(workers), "--quiet", "--keep-errors"], check=True, stdout=subprocess.DEVNULL)
    return store


def armbug_trials(store: Path) -> dict[int, dict]:
    """seed -> {status, metrics, key} of a store."""
    with sqlite3.connect(f"file:{store}?mode=ro", uri=True) as db:
        rows = db.execute("select key, seed, status, metrics from trials").fetchall()
    return {int(seed): {"key": key, "status": status, "metrics": json.loads(m or "{}")}
            for key, seed, status, m in rows}


def export_scenarios(row: Row, folder: Path, trials: dict[int, dict]) -> Path:
    """The row's scenarios from `armbug scenario`, each with armbug's start configuration."""
    path = folder / "scenarios.json"
    if path.exists():
        return path
    entries = []
    for seed in range(row.first, row.first + row.count):
        text = subprocess.run([sys.executable, "-m", "armbug.cli", "scenario", "--suite", row.suite, "--seed",
                               str(seed), *(["--robot", row.robot] if row.robot else [])], check=True,
                              capture_output=True, text=True).stdout
        entry: dict = {"scenario": json.loads(text)}
        trajectories = obstacle_trajectories(entry["scenario"])
        if trajectories:
            entry["obstacle_trajectories"] = trajectories
        npz = next(folder.rglob(f"{trials[seed]['key']}.npz"), None) if seed in trials else None
        if npz is not None:
            with np.load(npz) as record:
                if record["q"].shape[1] > 0:
                    entry["q_start"] = record["q"][0].tolist()
        entries.append(entry)
    path.write_text(json.dumps(entries))
    return path


def obstacle_trajectories(scenario: dict) -> list[dict]:
    """Each moving obstacle's centre [m] at t = k PEER_DT_S, k = 0 .. PEER_MAX_TIME_S / PEER_DT_S, as
    armbug moves it: [{"obstacle": index, "dt": [s], "centers": [[x, y, z], ...]}]."""
    from armbug.core.scenario import Scenario  # armbug's own reading of the motion

    steps = int(round(PEER_MAX_TIME_S / PEER_DT_S))
    out = []
    for k, obstacle in enumerate(Scenario.from_dict(scenario).obstacles):
        if obstacle.moving:
            centers = [obstacle.position_at(i * PEER_DT_S).tolist() for i in range(steps + 1)]
            out.append({"obstacle": k, "dt": PEER_DT_S, "centers": centers})
    return out


def run_peer(row: Row, scenarios: Path, folder: Path, python: str) -> Path:
    """The peer runner on the row's scenarios; its JSON."""
    out = folder / f"{row.peer}.json"
    if not out.exists():
        subprocess.run([python, str(HERE / f"{row.peer}_runner.py"), str(scenarios), "--link-clearance",
                        str(row.link_clearance), "--out", str(out), *row.peer_args], check=True,
                       stdout=sys.stderr)                    # one JSON line per run: the progress
    return out


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.3f}" if values else "n/a"


def table_lines(row: Row, trials: dict[int, dict], peer: dict) -> tuple[list[str], str]:
    """The row's two table lines, armbug's and the peer's, on the seeds both reach."""
    ours = {s: t["metrics"] for s, t in trials.items() if t["status"] == "reached"}
    theirs = {int(r["seed"]): r for r in peer["runs"] if r["reached"]}
    both = sorted(set(ours) & set(theirs))
    ratio = "path_ratio" if all(ours[s].get("path_ratio") is not None for s in both) and all(
        theirs[s]["path_ratio"] is not None for s in both) else "straight_ratio"
    seeds = f"{row.suite} {row.first}-{row.first + row.count - 1}"
    arm_clr = [t["metrics"]["min_clearance_arm"] for t in trials.values()
               if t["metrics"].get("min_clearance_arm") is not None]
    ee_clr = [t["metrics"]["min_clearance_ee"] for t in trials.values()
              if t["metrics"].get("min_clearance_ee") is not None]
    label = f"armbug {row.planner}/{row.controller} ({row.sim}" + (
        f", D = {row.arm_clearance} m)" if row.arm_clearance is not None else ")")
    statuses = sorted({r["status"] for r in peer["runs"]} - {"reached"})
    peer_fail = ", ".join(f"{s} {sum(r['status'] == s for r in peer['runs'])}" for s in statuses) or "-"
    ours_fail = sorted({t["status"] for t in trials.values()} - {"reached"})
    ours_fail_text = ", ".join(f"{s} {sum(t['status'] == s for t in trials.values())}" for s in ours_fail) or "-"
    return [
        f"| {label} | {seeds} | {len(ours)}/{len(trials)} | {min(ee_clr):.3f} | "
        f"{min(arm_clr):.3f} | {len(both)} | {_median([ours[s][ratio] for s in both])} | "
        f"{_median([ours[s]['time_ratio'] for s in both if ours[s].get('time_ratio') is not None])} | "
        f"{ours_fail_text} |",
        f"| {row.peer} (links {row.link_clearance} m) | {seeds} | {len(theirs)}/{len(peer['runs'])} | "
        f"{peer['summary']['min_ee_clearance']:.3f} | {peer['summary']['min_link_clearance']:.3f} | {len(both)} | "
        f"{_median([theirs[s][ratio] for s in both])} | "
        f"{_median([theirs[s]['time_ratio'] for s in both if theirs[s]['time_ratio'] is not None])} | {peer_fail} |",
    ], ratio


HEADER = ("| who | seeds | reached | min EE clr [m] | min link clr [m] | both reach | median {ratio} | "
          "median time ratio | failures |\n|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("table", choices=[*TABLES, "custom"])
    parser.add_argument("--out", type=Path, required=True, help="the folder for stores, scenarios, peer results")
    parser.add_argument("--workers", type=int, default=2, help="armbug sweep's workers")
    parser.add_argument("--peer-python", default=sys.executable,
                        help="the python of an environment with benchmarks/peers/requirements.txt (default this one)")
    parser.add_argument("--peer", choices=("mink", "neo"), help="custom: the peer")
    parser.add_argument("--suite", help="custom: the suite")
    parser.add_argument("--seeds", default="0:50", help="custom: FIRST:COUNT (default 0:50)")
    parser.add_argument("--planner", default="boundary-following")
    parser.add_argument("--controller", default="dls")
    parser.add_argument("--sim", default="kinematic")
    parser.add_argument("--arm-clearance", type=float, default=None, help="custom: armbug's qp.arm_clearance [m]")
    parser.add_argument("--robot", default=None, help="custom: armbug's --robot (e.g. panda; give the peer the same "
                        "arm with --peer-arg=--urdf=PATH --peer-arg=--ee-link=LINK)")
    parser.add_argument("--link-clearance", type=float, default=0.05, help="custom: the peer's link clearance [m]")
    parser.add_argument("--peer-arg", action="append", default=[], help="custom: passed to the runner (repeatable), "
                        "e.g. --peer-arg=--urdf=PATH --peer-arg=--ee-link=NAME")
    args = parser.parse_args()
    if args.table == "custom":
        if not args.peer or not args.suite:
            parser.error("custom needs --peer and --suite")
        first, count = (int(v) for v in args.seeds.split(":"))
        rows: tuple[Row, ...] = (Row(args.peer, args.suite, first, count, args.planner, args.controller, args.sim,
                                     args.arm_clearance, args.link_clearance, tuple(args.peer_arg), args.robot),)
    else:
        rows = TABLES[args.table]
    lines, ratio = [], "path_ratio"
    for row in rows:
        folder = args.out / row.name
        store = run_armbug(row, folder, args.workers)
        trials = armbug_trials(store)
        peer = json.loads(run_peer(row, export_scenarios(row, folder, trials), folder, args.peer_python).read_text())
        row_lines, ratio = table_lines(row, trials, peer)
        lines += row_lines
    print(HEADER.format(ratio=ratio.replace("_", " ")))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
