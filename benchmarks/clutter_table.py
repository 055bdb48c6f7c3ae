"""The clutter table of docs/results/clutter.md: every planner x dls/qp on clutter and clutter-hard.

    python benchmarks/clutter_table.py --out DIR [--trials 50] [--first-seed 0] [--arm-clearance 0.05]
        [--workers 2] [--rows planner/controller/suite,...] [--table-only] [--seeds 3,15,28 --tag NAME]
        [--mink ROW_DIR,MINK_JSON] [--pool ROW_DIR,ROW_DIR,...]

Runs `armbug bench --suite S --trials N --planners P --controller C --arm-clearance D` (not
for dls: DLS keeps no link clearance, and arm-aware's plans with it keep the QP's default) for
each row into DIR/<planner>_<controller>_<suite>/ (skipped when its results.csv exists) --
with `--first-seed F` > 0 (scenarios not tuned on), `armbug sweep` of seeds F..F+N-1 into
DIR/<planner>_<controller>_<suite>_<F>/results.sqlite instead (`--seeds` a list of seeds:
DIR/<planner>_<controller>_<suite>_<NAME>/ with `--tag NAME`) -- then prints the markdown
table from the rows' results stores: reached, collisions, the smallest arm
and end-effector clearances [m], median path over the straight line (reached trials), median
time [s], how many trials ran the fallback, median planning wall time [s] of those, and the
statuses of the failures.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np

PLANNERS = ("go-to-goal", "potential-field", "boundary-following", "arm-aware", "rrt-connect")
CONTROLLERS = ("qp", "dls")
SUITES = ("clutter", "clutter-hard")


def run_row(folder: Path, planner: str, controller: str, suite: str, trials: int, first_seed: int,
            clearance: float, workers: int, seeds: str = "") -> None:
    """Run the row into `folder` unless its store is complete; `seeds` ("3,15,..."): those
    seeds only (through armbug sweep)."""
    if (folder / "results.csv").exists() or (folder / "done").exists():
        return
    qp = controller == "qp"                  # DLS keeps no link clearance: no --arm-clearance
    if first_seed == 0 and not seeds:
        subprocess.run([sys.executable, "-m", "armbug.cli", "bench", "--suite", suite, "--trials", str(trials),
                        "--planners", planner, "--controller", controller,
                        *(["--arm-clearance", str(clearance)] if qp else []),
                        "--workers", str(workers), "--quiet", "--out", str(folder)], check=True,
                       stdout=subprocess.DEVNULL)
        return
    folder.mkdir(parents=True, exist_ok=True)
    config = folder / "sweep.toml"
    config.write_text(f'[grid]\nplanners = ["{planner}"]\ncontrollers = ["{controller}"]\nsuites = ["{suite}"]\n'
                      + (f'seeds = [{seeds}]\n' if seeds else f'seeds = {{ start = {first_seed}, count = {trials} }}\n')
                      + (f'[params]\n"qp.arm_clearance" = [{clearance}]\n' if qp else '')
                      + '[sweep]\nsave_trajectories = true\n')
    subprocess.run([sys.executable, "-m", "armbug.cli", "sweep", str(config), "--store",
                    str(folder / "results.sqlite"), "--workers", str(workers), "--quiet"], check=True,
                   stdout=subprocess.DEVNULL)
    (folder / "done").write_text("")


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.3f}" if values else "n/a"


def _median_int(values: list[float]) -> str:
    return f"{statistics.median(values):.0f}" if values else "n/a"


def _trials(folder: Path) -> list[tuple[int, str, dict[str, float]]]:
    """(seed, status, metrics) of every trial in the row's results store."""
    with sqlite3.connect(folder / "results.sqlite") as store:
        rows = store.execute("select seed, status, metrics from trials").fetchall()
    return [(int(seed), status, {k: v for k, v in json.loads(m or "{}").items() if v is not None})
            for seed, status, m in rows]


EE_LINK_INDEX = 6
"""The iiwa's end-effector link (its clearance rule is its own: min(D, d_min - its reach))."""


def min_other_link_m(folder: Path) -> str:
    """The smallest arm clearance [m] over the recorded steps whose closest link is not the EE
    link (from the row's trajectory files; n/a without them)."""
    values = []
    for path in folder.rglob("*.npz"):
        with np.load(path) as record:
            other = record["closest_link"] != EE_LINK_INDEX
            if np.any(other):
                values.append(float(np.nanmin(record["d_arm"][other])))
    return f"{min(values):.3f}" if values else "n/a"


def table_row(folder: Path, label: str) -> str:
    """One markdown row from a row's results store; `label` names planner, controller, suite."""
    trials = _trials(folder)
    reached = [m for _, st, m in trials if st == "reached"]
    fallback = [m for _, _, m in trials if m.get("fallback_count", 0) > 0]
    planning = [m["planning_time"] for _, _, m in trials if m.get("planning_time", 0.0) > 0.0]
    failures = Counter(st for _, st, _ in trials if st != "reached")
    failed = sorted(seed for seed, st, _ in trials if st != "reached")
    arm = [m["min_clearance_arm"] for _, _, m in trials if "min_clearance_arm" in m]
    ee = [m["min_clearance_ee"] for _, _, m in trials if "min_clearance_ee" in m]
    cells = [*label.split("/"), f"{len(reached)}/{len(trials)}", str(failures.get("collision", 0)),
             f"{min(arm):.3f}" if arm else "n/a", min_other_link_m(folder), f"{min(ee):.3f}" if ee else "n/a",
             _median([m["straight_ratio"] for m in reached]), _median([m["time"] for m in reached]),
             str(len(fallback)), _median(planning),
             (", ".join(f"{k} {v}" for k, v in sorted(failures.items())) + f" (seeds {failed})") if failed else "-"]
    return "| " + " | ".join(cells) + " |"


FALLBACK_HEADER = ("| planner | controller | suite | fallback trials | reached | collisions | min arm clr [m] | "
                   "median planning [ms] | median planning CPU [ms] | median planning checks | "
                   "median path / straight | median time / straight at cap | max EE speed [m/s] | planning capped |\n"
                   "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def fallback_row(folder: Path, label: str) -> str:
    """One markdown row of issue 24's bars over the row's trials that ran the fallback: medians of
    the planning wall and CPU time [ms] (summed per trial) and validity checks, of the EE path over the
    straight line and of the trial time over the straight line's time at the speed cap (reached
    trials); the largest EE speed of any trial [m/s]; how many trials hit the planning cap."""
    from armbug.core.scenario import make_scenario
    from armbug.planners.base import MAX_SPEED_M_S

    trials = _trials(folder)
    fell = [(seed, st, m) for seed, st, m in trials if m.get("fallback_count", 0) > 0]
    reached = [(seed, m) for seed, st, m in fell if st == "reached"]
    suite = label.split("/")[2]

    def time_ratio(seed: int, m: dict[str, float]) -> float:
        scenario = make_scenario(suite, seed)
        straight_s = float(np.linalg.norm(np.subtract(scenario.target, scenario.start))) / MAX_SPEED_M_S
        return m["time"] / straight_s

    cells = [*label.split("/"), f"{len(fell)}/{len(trials)}", f"{len(reached)}/{len(fell)}",
             str(sum(st == "collision" for _, st, _ in fell)),
             f"{min(m['min_clearance_arm'] for _, _, m in fell):.3f}" if fell else "n/a",
             _median_int([1e3 * m["planning_time"] for _, _, m in fell]),
             _median_int([1e3 * m["planning_cpu_time"] for _, _, m in fell if "planning_cpu_time" in m]),
             _median_int([m["planning_checks"] for _, _, m in fell if "planning_checks" in m]),
             _median([m["straight_ratio"] for _, m in reached]),
             _median([time_ratio(seed, m) for seed, m in reached]),
             f"{max(m.get('max_ee_speed', 0.0) for _, _, m in trials):.3f}",
             str(sum(bool(m.get("planning_capped")) for _, _, m in trials))]
    return "| " + " | ".join(cells) + " |"


def pooled_fallback_row(out: Path, names: list[str]) -> str:
    """`fallback_row` over the union of several rows' stores (names under OUT, all of one
    planner/controller/suite: e.g. a suite's fallback seeds run in parts)."""
    pooled = out / ("pooled_" + "+".join(names))
    pooled.mkdir(parents=True, exist_ok=True)
    store = pooled / "results.sqlite"
    store.unlink(missing_ok=True)
    with sqlite3.connect(store) as target:
        target.execute("create table trials (seed integer, status text, metrics text)")
        for name in names:
            with sqlite3.connect(out / name / "results.sqlite") as source:
                target.executemany("insert into trials values (?, ?, ?)",
                                   source.execute("select seed, status, metrics from trials").fetchall())
    planner, controller, suite = names[0].split("_")[:3]
    return fallback_row(pooled, f"{planner}/{controller}/{suite}")


def both_reached(first: Path, second: Path) -> str:
    """Median path over the straight line of two rows on the seeds both reach (and how many)."""
    a = {seed: m for seed, st, m in _trials(first) if st == "reached"}
    b = {seed: m for seed, st, m in _trials(second) if st == "reached"}
    common = sorted(set(a) & set(b))
    return (f"on the {len(common)} seeds both reach: {first.name} {_median([a[k]['straight_ratio'] for k in common])}, "
            f"{second.name} {_median([b[k]['straight_ratio'] for k in common])}")


def against_mink(folder: Path, mink_json: Path, suite: str) -> str:
    """Median path over the straight line of a row and of mink on the seeds both reach; mink's
    per-seed `path` [m] (the EE path length to the target, from mink_clutter_runner.py --out)
    over |target - start| of the same scenario (its own path_ratio treats the nearest obstacle
    as a point, so it is not used)."""
    from armbug.core.scenario import make_scenario
    runs = json.loads(mink_json.read_text())["runs"]
    mink = {}
    for run in runs:
        if run["success"]:
            scenario = make_scenario(suite, int(run["seed"]))
            mink[int(run["seed"])] = run["path"] / float(np.linalg.norm(np.subtract(scenario.target, scenario.start)))
    ours = {seed: m["straight_ratio"] for seed, st, m in _trials(folder) if st == "reached"}
    common = sorted(set(ours) & set(mink))
    return (f"on the {len(common)} seeds both reach (mink {len(mink)}/{len(runs)}): {folder.name} "
            f"{_median([ours[k] for k in common])}, mink {_median([mink[k] for k in common])}")


HEADER = ("| planner | controller | suite | reached | collisions | min arm clr [m] | min clr, EE link not "
          "closest [m] | min EE clr [m] | median path / straight | median time [s] | fallback trials | "
          "median planning [s] | failures |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    """Run the missing rows, print the table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--trials", type=int, default=50)
    p.add_argument("--first-seed", type=int, default=0, help="seeds F..F+N-1 (F > 0: through armbug sweep)")
    p.add_argument("--arm-clearance", type=float, default=0.05)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--rows", default="", help="planner/controller/suite,... (default: every combination)")
    p.add_argument("--seeds", default="", help="a comma-separated seed list instead (through armbug sweep)")
    p.add_argument("--tag", default="seeds", help="the folder suffix of a --seeds row")
    p.add_argument("--table-only", action="store_true", help="only print the table of the rows already run")
    p.add_argument("--both", default="", help="ROW_DIR_A,ROW_DIR_B (names under --out): also print their "
                   "median path ratios on the seeds both reach")
    p.add_argument("--pool", default="", help="ROW_DIR,ROW_DIR,... (names under --out, one planner/controller/"
                   "suite): also print the fallback row over their trials together")
    p.add_argument("--mink", default="", help="ROW_DIR,MINK_JSON: also compare the row (name under --out) with "
                   "mink's per-seed results (mink_clutter_runner.py --out) on the seeds both reach")
    args = p.parse_args()
    combos = ([tuple(r.split("/")) for r in args.rows.split(",")] if args.rows else
              [(pl, c, s) for s in SUITES for c in CONTROLLERS for pl in PLANNERS])
    lines, fallback_lines = [HEADER], [FALLBACK_HEADER]
    for planner, controller, suite in combos:
        tail = f"_{args.tag}" if args.seeds else f"_{args.first_seed}" if args.first_seed > 0 else ""
        folder = args.out / f"{planner}_{controller}_{suite}{tail}"
        if not args.table_only:
            run_row(folder, planner, controller, suite, args.trials, args.first_seed, args.arm_clearance, args.workers,
                    args.seeds)
        if (folder / "results.sqlite").exists():
            lines.append(table_row(folder, f"{planner}/{controller}/{suite}"))
            if planner in ("arm-aware", "rrt-connect"):
                fallback_lines.append(fallback_row(folder, f"{planner}/{controller}/{suite}"))
    if args.both:
        first, second = args.both.split(",")
        lines.append(both_reached(args.out / first, args.out / second))
    if args.mink:
        row, mink_json = args.mink.split(",")
        lines.append(against_mink(args.out / row, Path(mink_json), row.split("_")[2]))
    if args.pool:
        fallback_lines.append(pooled_fallback_row(args.out, args.pool.split(",")))
    if len(fallback_lines) > 1:
        lines += ["", "Trials that ran the fallback (issue 24's bars):", "", *fallback_lines]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
