"""How long the potential field stalls in front of the obstacle, and whether it escapes.

    python benchmarks/potential_field_stall.py [--trials 50] [--workers N]

Runs the potential-field planner on the seed suite in the point, kinematic and dynamic sims
with the deadlock stop switched off (30 s limit), and reports per sim: how many trials
escaped (the end effector got past the obstacle), the stall length (longest stretch slower
than 10 mm/s away from the goal), the lateral offset from the start-target line when the
stall began, and how the trials ended. The README's potential-field section quotes it.

The stall is a saddle point: on the start-target line, attraction (saturated at v_max) and
repulsion (balanced at d_min) cancel, and a lateral offset delta grows as exp(lambda t) with
lambda = v_max (1/d_min - 1/(b + d_min)), b = |target - obstacle|. So the predicted stall is
ln(delta_exit / delta_0) / lambda, with delta_exit = STALL_SPEED / lambda; the script prints
that prediction beside the measurement.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from armbug import run_trial, seed_scenario
from armbug.core.metrics import STALL_SPEED_M_S
from armbug.planners.base import MAX_SPEED_M_S

SIMS = ("point", "kinematic", "dynamic")


def one(job: tuple[str, int]) -> dict:
    sim, seed = job
    scenario = seed_scenario(seed)
    result = run_trial(scenario, planner="potential-field", sim=sim, deadlock_time=math.inf)
    traj = result.trajectory
    axis = (scenario.target - scenario.start) / np.linalg.norm(scenario.target - scenario.start)
    rel = traj.x - scenario.obstacles[0].center_world
    along = rel @ axis                                    # < 0 before the obstacle
    lateral = np.linalg.norm(rel - np.outer(along, axis), axis=1)
    speed = np.linalg.norm(np.diff(traj.x, axis=0), axis=1) / np.diff(traj.t)
    slow = np.flatnonzero(speed < STALL_SPEED_M_S)
    onset = int(slow[0]) if slow.size else 0
    b = float(np.linalg.norm(scenario.target - scenario.obstacles[0].center_world))
    rate = MAX_SPEED_M_S * (1.0 / scenario.d_min - 1.0 / (b + scenario.d_min))    # lambda [1/s]
    delta_0 = max(float(lateral[onset]), np.finfo(float).tiny)
    predicted = math.log(STALL_SPEED_M_S / rate / delta_0) / rate
    return {"sim": sim, "seed": seed, "status": result.status, "predicted": predicted,
            "escaped": bool(np.any(along > 0.0)), "stall": result.metrics["longest_stall"],
            "lateral_at_onset": float(lateral[onset]), "lateral_max": float(lateral.max())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    jobs = [(sim, s) for sim in SIMS for s in range(args.trials)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    print(f"potential-field, seed suite, {args.trials} trials per sim, deadlock stop off, 30 s limit")
    print(f"{'sim':10s} {'escaped':>8s} {'stall med [s]':>14s} {'stall min-max [s]':>18s} "
          f"{'lateral at onset med [m]':>25s} {'predicted med [s]':>18s}  endings")
    for sim in SIMS:
        rs = [r for r in rows if r["sim"] == sim]
        stalls = [r["stall"] for r in rs]
        endings: dict[str, int] = {}
        for r in rs:
            endings[r["status"]] = endings.get(r["status"], 0) + 1
        print(f"{sim:10s} {sum(r['escaped'] for r in rs):>5d}/{len(rs):<2d} {statistics.median(stalls):14.2f} "
              f"{min(stalls):8.2f}-{max(stalls):<9.2f} {statistics.median(r['lateral_at_onset'] for r in rs):25.2e}"
              f" {statistics.median(r['predicted'] for r in rs):18.2f}  {endings}")


if __name__ == "__main__":
    main()
