"""The cost of one whole-arm validity check of the joint-space fallback (supervisors/clearance.py).

    python benchmarks/clearance_check_cost.py [--suite clutter] [--seed 4] [--checks 2000] [--repeats 5]

Times `ArmClearanceChecker.valid` on `--checks` uniformly drawn joint configurations of the
scenario (the QP at arm clearance 0.05 m, its EE-link rule) and prints the median over
`--repeats` runs of the mean cost per check [ms] (wall and process CPU time), and the share
that needed the mesh query.
On a shared machine run it beside the planning-time figures it explains.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from armbug.control import make_controller
from armbug.core import iiwa
from armbug.core.scenario import make_scenario
from armbug.supervisors import ArmClearanceChecker, supervision_clearances

ARM_CLEARANCE_M = 0.05
"""The issue's arm clearance [m]."""


def main() -> None:
    """Time the checks, print the medians."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--suite", default="clutter")
    p.add_argument("--seed", type=int, default=4)
    p.add_argument("--checks", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    scenario = make_scenario(args.suite, args.seed)
    arm_m, ee_m = supervision_clearances(make_controller("qp", {"arm_clearance": ARM_CLEARANCE_M}), scenario.d_min)
    checker = ArmClearanceChecker(scenario.obstacles, scenario.d_min, arm_m, ee_m)
    q_rad = np.random.default_rng(0).uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD, size=(args.checks, 7))
    costs_ms, cpu_ms = [], []
    try:
        for _ in range(args.repeats):
            started, cpu_started = time.perf_counter(), time.process_time()
            for q in q_rad:
                checker.valid(q)
            costs_ms.append((time.perf_counter() - started) / args.checks * 1e3)
            cpu_ms.append((time.process_time() - cpu_started) / args.checks * 1e3)
        mesh = checker.counters.mesh_checks / max(checker.counters.checks, 1)
    finally:
        checker.close()
    print(f"{args.suite} {args.seed}: {statistics.median(costs_ms):.3f} ms per check (median of {args.repeats}; "
          f"runs {', '.join(f'{c:.3f}' for c in costs_ms)}), CPU {statistics.median(cpu_ms):.3f} ms per check, "
          f"mesh query in {mesh:.0%}")


if __name__ == "__main__":
    main()
