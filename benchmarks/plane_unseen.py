"""Issue 25's unseen maps: boundary following on 2-D maps no suite draws and nobody tuned on --
fields (separate discs and yawed boxes), dense fields (up to 18 drawn within 2 m of the line, as
many as fit 2 d_min + 5 cm apart: 6-9), walls,
U-traps (a U whose mouth lips close: the goal is unreachable), L-corners and twin discs -- each
trajectory checked against the map itself.

For every trial: the status (reached; `loop` where the map is a trap: the visibility graph finds
no path), the controlled point's clearance from the obstacles' own distances at every recorded
point, the Husky's footprint at every 10th recorded pose (core.planar, exact for convex shapes),
and the path length over the visibility graph's shortest path (core.yardstick).

    python benchmarks/plane_unseen.py --seeds 10 --sim point      # or kinematic, dynamic
    python benchmarks/plane_unseen.py --replay OUT                 # a bench --out's 2-D trajectories

`--replay OUT` makes the same checks on the trajectories a `armbug bench --suite <2-D suite>
--out OUT` saved (every trial of its results.sqlite, rebuilt from its suite and seed).
"""

from __future__ import annotations

import argparse
import math
import sqlite3
import statistics
import sys
from contextlib import closing

import numpy as np

from armbug.core.husky import HALF_LENGTH_M, HALF_WIDTH_M
from armbug.core.obstacles import BoxObstacle, Obstacle, SphereObstacle
from armbug.core.planar import footprint_box, footprint_clearance_m
from armbug.core.planar_map import obstacle_gap_m
from armbug.core.records import Trajectory
from armbug.core.scenario import Scenario, make_scenario
from armbug.core.scenario_2d import concave_shape, field_2d_scenario
from armbug.core.yardstick import visibility_shortest_path_m
from armbug.trial import run_trial

SEED_OFFSET = 100_000
"""Seeds far from every suite's first ones (the suites' tables use 0-49)."""
KINDS = ("field", "dense-field", "wall", "u-trap", "l-corner", "twin-discs")
DENSE_COUNT = (12, 18)
"""A dense field's obstacles ..."""
DENSE_HALF_WIDTH_M = 2.0
"""... whose centres lie within this [m] of the line (field-2d: 1.5 m + 0.4 m per obstacle) ..."""
DENSE_GAP_M = 0.05
"""... their d_min regions this far apart [m] at least (disjoint convex regions: solvable) ..."""
END_CLEARANCE_M = 0.3
"""... and start and target this far [m] outside every region."""
DENSE_DRAWS = 4000
"""Candidate obstacles drawn for one dense field."""


def _dense_field(rng: np.random.Generator, seed: int) -> Scenario:
    """12-18 separate discs and yawed boxes near the line of an 8-12 m task (d_min 0.6-0.9 m)."""
    d_min = float(rng.uniform(0.6, 0.9))
    start, target, heading = _ends(rng, float(rng.uniform(8.0, 12.0)))
    side = np.array([-math.sin(heading), math.cos(heading)])
    want = int(rng.integers(DENSE_COUNT[0], DENSE_COUNT[1] + 1))
    placed: list[Obstacle] = []
    for _ in range(DENSE_DRAWS):
        centre = (start + rng.uniform(0.1, 0.9) * (target - start)
                  + rng.uniform(-DENSE_HALF_WIDTH_M, DENSE_HALF_WIDTH_M) * side)
        candidate: Obstacle = (SphereObstacle(centre, radius_m=float(rng.uniform(0.2, 0.5))) if rng.random() < 0.5
                               else BoxObstacle(centre, half_extents_m=rng.uniform(0.15, 0.5, size=2),
                                                yaw_rad=float(rng.uniform(-math.pi, math.pi))))
        if (all(candidate.surface_distance_m(p) > d_min + END_CLEARANCE_M for p in (start, target))
                and all(obstacle_gap_m(candidate, o) > 2.0 * d_min + DENSE_GAP_M for o in placed)):
            placed.append(candidate)
            if len(placed) == want:
                break
    return Scenario(name=f"unseen-dense-field-{seed}", seed=seed, start=start, target=target, d_min=d_min,
                    obstacles=tuple(placed))


def _ends(rng: np.random.Generator, length: float) -> tuple[np.ndarray, np.ndarray, float]:
    heading = rng.uniform(-math.pi, math.pi)
    axis = np.array([math.cos(heading), math.sin(heading)])
    return -0.5 * length * axis, 0.5 * length * axis, heading


def make_map(kind: str, seed: int) -> Scenario:
    """One unseen map of `kind` from `seed` (d_min 0.6-0.9 m, tasks 5-12 m)."""
    rng = np.random.default_rng(SEED_OFFSET + seed)
    d_min = float(rng.uniform(0.6, 0.9))
    if kind == "field":
        base = field_2d_scenario(SEED_OFFSET + seed)
        return Scenario(name=f"unseen-field-{seed}", seed=seed, start=base.start, target=base.target,
                        d_min=base.d_min, obstacles=base.obstacles)
    if kind == "dense-field":
        return _dense_field(rng, seed)
    start, target, heading = _ends(rng, float(rng.uniform(7.0, 12.0)))
    turn = heading + float(rng.uniform(-0.3, 0.3))
    obstacles: tuple[Obstacle, ...]
    if kind == "twin-discs":
        radius = float(rng.uniform(0.2, 0.5))
        side = np.array([-math.sin(heading), math.cos(heading)])
        gap = 2.0 * (radius + d_min) + float(rng.uniform(0.05, 0.6))      # the point fits between them
        middle = float(rng.uniform(-0.4, 0.4)) * side
        obstacles = tuple(SphereObstacle(middle + s * 0.5 * gap * side, radius_m=radius) for s in (1.0, -1.0))
    elif kind == "u-trap":
        span = d_min + 0.15 + float(rng.uniform(0.1, 0.4))              # the goal is free inside ...
        depth = 2.0 * d_min + float(rng.uniform(1.0, 1.5))
        target = np.zeros(2)
        back = target + (0.15 + d_min + 0.2) * np.array([math.cos(turn), math.sin(turn)])
        u = concave_shape("u", span, depth, back, turn)
        c, s = math.cos(turn), math.sin(turn)
        lip_half = 0.5 * (span - 0.15 - 0.8 * d_min)                      # ... the mouth 1.6 d_min < 2 d_min wide
        mouth_x = -(depth - 0.15)
        lips = []
        for sign in (1.0, -1.0):
            local = np.array([mouth_x, sign * (span - 0.15 - lip_half)])
            lips.append(BoxObstacle(back + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]]),
                                    half_extents_m=np.array([0.15, lip_half]), yaw_rad=turn))
        obstacles = (*u, *lips)
        start = target - 6.0 * np.array([c, s])
    else:
        kind_shape = {"wall": "wall", "l-corner": "l"}[kind]
        span, depth = float(rng.uniform(1.2, 2.2)), float(rng.uniform(1.5, 2.5))
        middle = 0.5 * (start + target)
        if kind_shape == "l":
            middle = middle - np.array([-math.sin(turn), math.cos(turn)]) * (span - 0.15 - d_min)
        obstacles = concave_shape(kind_shape, span, depth, middle, turn)
    return Scenario(name=f"unseen-{kind}-{seed}", seed=seed, start=start, target=target, d_min=d_min,
                    obstacles=obstacles)


def checks(kind: str, seed: int, scenario: Scenario, status: str, traj: Trajectory) -> dict[str, float | str | None]:
    """The independent checks of one recorded trial against its map."""
    x_clearance = min(min(o.surface_distance_m(x) for o in scenario.obstacles) for x in traj.x)
    body = None
    if traj.pose.ndim == 2 and traj.pose.shape[1] == 3 and len(traj.pose):
        body = min(footprint_clearance_m(footprint_box(pose, HALF_LENGTH_M, HALF_WIDTH_M), o)
                   for pose in traj.pose[::10] for o in scenario.obstacles)
    shortest = visibility_shortest_path_m(scenario.start, scenario.target, scenario.obstacles, scenario.d_min)
    length = float(np.sum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1)))
    expected = "loop" if shortest is None else "reached"
    return {"kind": kind, "seed": seed, "status": status, "expected": expected,
            "dip": scenario.d_min - x_clearance, "body": body,
            "ratio": length / shortest if shortest and status == "reached" else None}


def check(kind: str, seed: int, sim: str) -> dict[str, float | str | None]:
    """Run one map; its status and the independent checks."""
    scenario = make_map(kind, seed)
    result = run_trial(scenario, sim=sim)
    return checks(kind, seed, scenario, result.status, result.trajectory)


def replay(out_dir: str) -> list[dict[str, float | str | None]]:
    """The checks on every 2-D trial a bench --out saved in out_dir (kind: suite/planner/sim); the
    store is read through SQLite read-only, so a bench still writing it can be checked so far."""
    rows = []
    with closing(sqlite3.connect(f"file:{out_dir}/results.sqlite?mode=ro", uri=True)) as db:
        stored = db.execute("SELECT key, suite, seed, planner, sim, status FROM trials ORDER BY rowid").fetchall()
    for key, suite, seed, planner, sim, status in stored:
        scenario = make_scenario(suite, int(seed))
        if scenario.dim != 2 or status == "error":
            continue
        traj = Trajectory.load_npz(f"{out_dir}/trajectories/{key}.npz")
        rows.append(checks(f"{suite}/{planner}/{sim}", int(seed), scenario, status, traj))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help="maps of each kind (default 10)")
    parser.add_argument("--first-seed", type=int, default=0, help="the first map seed of each kind (default 0)")
    parser.add_argument("--sim", default="point", choices=("point", "kinematic", "dynamic"))
    parser.add_argument("--kinds", default=",".join(KINDS), help=f"comma-separated, of {', '.join(KINDS)}")
    parser.add_argument("--replay", metavar="OUT", help="check a bench --out's saved 2-D trajectories instead")
    args = parser.parse_args()
    if args.replay:
        rows = replay(args.replay)
        kinds = list(dict.fromkeys(str(r["kind"]) for r in rows))
    else:
        kinds = args.kinds.split(",")
        rows = []
        for kind in kinds:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                rows.append(check(kind, seed, args.sim))
                print(f"{kind} {seed}: {rows[-1]}", file=sys.stderr, flush=True)   # progress
    print("| kind | maps | as expected | reached | loop | other | max dip [m] | min body [m] | ratio p50 | worst |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind in kinds:
        mine = [r for r in rows if r["kind"] == kind]
        ratios = [float(r["ratio"]) for r in mine if r["ratio"] is not None]   # type: ignore[arg-type]
        bodies = [float(r["body"]) for r in mine if r["body"] is not None]      # type: ignore[arg-type]
        good = sum(r["status"] == r["expected"] for r in mine)
        reached = sum(r["status"] == "reached" for r in mine)
        loops = sum(r["status"] == "loop" for r in mine)
        body_text = f"{min(bodies):.3f}" if bodies else "-"
        ratio_text = f"{statistics.median(ratios):.3f} | {max(ratios):.3f}" if ratios else "- | -"
        dip = max(float(r["dip"]) for r in mine)                                 # type: ignore[arg-type]
        print(f"| {kind} | {len(mine)} | {good} | {reached} | {loops} | {len(mine) - reached - loops} | "
              f"{dip:.3f} | {body_text} | {ratio_text} |")
    for r in rows:
        if r["status"] != r["expected"]:
            print(f"unexpected: {r}")


if __name__ == "__main__":
    main()
