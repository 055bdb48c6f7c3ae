"""Independent replay of moving-workcell trials: every link's clearance from every obstacle at its
TRUE position at every recorded step, in a fresh PyBullet client that shares nothing with armbug.

The obstacles' positions come from the scenario JSON through this file's own reading of `path`,
`sweep` and `velocity` (numpy's interp and sin, not armbug.core.motion), their bodies from
PyBullet's own shapes, the arm from pybullet_data's iiwa at the recorded joint positions. Prints
one JSON line per trial (suite, seed, status, smallest replayed link clearance [m], the
record's [m], their difference) and a summary line: how many trials keep clearance - tolerance.

    python benchmarks/workcell_replay.py --suite workcell-moving --seeds 0-49 --planner arm-aware \
        --controller qp --arm-clearance 0.05
    python benchmarks/workcell_replay.py --bench OUT --arm-clearance 0.05    # a bench's saved trajectories

`--bench OUT` replays what `armbug bench ... --out OUT` saved (results.csv and
trajectories/KEY.npz) instead of running the trials again.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
import pybullet_data

from armbug.core.scenario import make_scenario
from armbug.trial import run_trial

TOLERANCE_M = 0.01
"""The issue's bar: every link >= arm clearance - this [m]."""
QUERY_M = 5.0
"""getClosestPoints' search radius [m]: the whole workspace."""
POINT_RADIUS_M = 0.002
"""A point obstacle's stand-in ball [m] (as the trial's)."""


def center_at(obstacle: dict[str, Any], t_s: float) -> np.ndarray:
    """The obstacle's centre [m] at t [s], from its scenario.json entry alone."""
    c0 = np.array(obstacle["center"], dtype=float)
    if "velocity" in obstacle:
        return c0 + np.array(obstacle["velocity"], dtype=float) * t_s
    if "sweep" in obstacle:
        s = obstacle["sweep"]
        u = np.array(s["axis"], dtype=float)
        u /= np.linalg.norm(u)
        phase = s.get("phase", 0.0)
        return c0 + s["amplitude"] * (math.sin(2 * math.pi * t_s / s["period"] + phase) - math.sin(phase)) * u
    if "path" in obstacle:
        p = obstacle["path"]
        times, points = np.array(p["times"], dtype=float), np.array(p["points"], dtype=float)
        if p.get("end", "hold") == "loop" and t_s >= times[-1]:
            t_s = times[0] + (t_s - times[0]) % (times[-1] - times[0])
        return np.array([np.interp(t_s, times, points[:, k]) for k in range(points.shape[1])])
    return c0


def _body(cid: int, obstacle: dict[str, Any]) -> int:
    kind = obstacle["type"]
    if kind == "box":
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=obstacle["half_extents"], physicsClientId=cid)
    else:
        radius = obstacle.get("radius", POINT_RADIUS_M)
        shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=radius, physicsClientId=cid)
    return int(pb.createMultiBody(0.0, shape, -1, obstacle["center"], obstacle.get("orientation", [0, 0, 0, 1]),
                                  physicsClientId=cid))


def replay_min_clearance_m(scenario: dict[str, Any], t_s: np.ndarray, q_rad: np.ndarray) -> float:
    """The smallest link-obstacle surface distance [m] over the recorded steps (t (T,), q (T, 7))."""
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        robot = pb.loadURDF("kuka_iiwa/model.urdf", [0, 0, 0], useFixedBase=True, physicsClientId=cid)
        bodies = [_body(cid, o) for o in scenario["obstacles"]]
        offsets = [POINT_RADIUS_M if o["type"] == "point" else 0.0 for o in scenario["obstacles"]]
        smallest = math.inf
        for t, q in zip(t_s.tolist(), q_rad):
            for j, value in enumerate(q.tolist()):
                pb.resetJointState(robot, j, value, physicsClientId=cid)
            for body, o in zip(bodies, scenario["obstacles"]):
                pb.resetBasePositionAndOrientation(body, center_at(o, t).tolist(), o.get("orientation", [0, 0, 0, 1]),
                                                   physicsClientId=cid)
            for body, offset in zip(bodies, offsets):
                found = pb.getClosestPoints(robot, body, QUERY_M, physicsClientId=cid)
                distances = [c[8] + offset for c in found if c[3] >= 0]
                if distances:
                    smallest = min(smallest, min(distances))
        return smallest
    finally:
        pb.disconnect(physicsClientId=cid)


def _seeds(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="workcell-moving")
    parser.add_argument("--seeds", default="0-9")
    parser.add_argument("--planner", default="arm-aware")
    parser.add_argument("--controller", default="qp")
    parser.add_argument("--sim", default="dynamic")
    parser.add_argument("--arm-clearance", type=float, default=0.05)
    parser.add_argument("--bench", type=Path, help="replay this bench folder's saved trajectories")
    args = parser.parse_args()
    if args.bench is not None:
        _replay_bench(args.bench, args.arm_clearance)
        return
    kept, total, statuses = 0, 0, {}
    for seed in _seeds(args.seeds):
        scenario = make_scenario(args.suite, seed)
        result = run_trial(scenario, planner=args.planner, sim=args.sim, controller=args.controller,
                           controller_params={"arm_clearance": args.arm_clearance})
        replayed = replay_min_clearance_m(scenario.to_dict(), result.trajectory.t, result.trajectory.q)
        recorded = result.metrics["min_clearance_arm"]
        ok = replayed >= args.arm_clearance - TOLERANCE_M
        kept, total = kept + ok, total + 1
        statuses[result.status] = statuses.get(result.status, 0) + 1
        print(json.dumps({"suite": args.suite, "seed": seed, "status": result.status, "replayed_m": replayed,
                          "recorded_m": recorded, "difference_m": replayed - recorded, "kept": ok}), flush=True)
    print(json.dumps({"trials": total, "kept_clearance_minus_tolerance": kept, "statuses": statuses,
                      "arm_clearance_m": args.arm_clearance, "tolerance_m": TOLERANCE_M}))


def _replay_bench(folder: Path, arm_clearance_m: float) -> None:
    """Replay every trial of a bench folder (results.csv, trajectories/KEY.npz)."""
    with (folder / "results.csv").open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    kept, worst, missing = 0, math.inf, []
    for row in rows:
        path = folder / "trajectories" / f"{row['key']}.npz"
        if not path.exists():                     # no record (an `error` trial): nothing to replay
            missing.append(int(row["seed"]))
            continue
        record = np.load(path)
        scenario = make_scenario(row["suite"], int(row["seed"])).to_dict()
        replayed = replay_min_clearance_m(scenario, record["t"], record["q"])
        recorded = float(row["min_clearance_arm"])
        ok = replayed >= arm_clearance_m - TOLERANCE_M
        kept, worst = kept + ok, min(worst, replayed)
        print(json.dumps({"planner": row["planner"], "seed": int(row["seed"]), "status": row["status"],
                          "replayed_m": replayed, "recorded_m": recorded, "difference_m": replayed - recorded,
                          "kept": ok}), flush=True)
    print(json.dumps({"trials": len(rows), "replayed": len(rows) - len(missing), "not_recorded_seeds": missing,
                      "kept_clearance_minus_tolerance": kept, "smallest_replayed_m": worst,
                      "arm_clearance_m": arm_clearance_m, "tolerance_m": TOLERANCE_M}))


if __name__ == "__main__":
    main()
