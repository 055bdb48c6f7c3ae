"""The cost of one whole-arm validity check of the joint-space fallback (supervisors/clearance.py).

    python benchmarks/clearance_check_cost.py [--suite clutter] [--seed 4] [--checks 2000] [--repeats 5]
        [--motions 300]

Times `ArmClearanceChecker.valid` on `--checks` uniformly drawn joint configurations of the
scenario (the QP at arm clearance 0.05 m, its EE-link rule) and prints the median over
`--repeats` runs of the mean cost per check [ms] (wall and process CPU time), and the share
that needed the mesh query. With `--motions M`: also M straight joint motions (from a uniformly
drawn valid configuration, MOTION_RAD long in a random direction, states every MOTION_STEP_RAD) checked
as the planner checks a motion, state by state with `valid` until one fails, and as one
`first_invalid` call (the same states checked, the same answers): the CPU per checked state of each.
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
MOTION_RAD = 0.5
"""A timed motion's length [rad] (joint-space distance) ..."""
MOTION_STEP_RAD = 0.055
"""... and its states' spacing [rad] (about the planner's resolution, STATE_RESOLUTION of the iiwa's box)."""


def _motions(checker: ArmClearanceChecker, starts_rad: np.ndarray, rng: np.random.Generator,
             repeats: int) -> tuple[float, float, int]:
    """Median CPU per checked state [ms] of the motions checked state by state and batched, and
    how many states each way checked per repeat (equal by construction: asserted)."""
    directions = rng.normal(size=starts_rad.shape)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    count = int(round(MOTION_RAD / MOTION_STEP_RAD))
    fractions = np.arange(1, count + 1)[:, None] * MOTION_STEP_RAD
    motions = [q + fractions * d for q, d in zip(starts_rad, directions)]
    relaxed = np.zeros(count, dtype=bool)
    single_ms, batch_ms, checked = [], [], 0
    for _ in range(repeats):
        first = checker.counters.checks
        started = time.process_time()
        for states in motions:
            all(checker.valid(q) for q in states)
        single_ms.append(time.process_time() - started)
        checked = checker.counters.checks - first
        first = checker.counters.checks
        started = time.process_time()
        for states in motions:
            checker.first_invalid(states, relaxed)
        batch_ms.append(time.process_time() - started)
        assert checker.counters.checks - first == checked
    return (statistics.median(single_ms) / checked * 1e3, statistics.median(batch_ms) / checked * 1e3, checked)


def main() -> None:
    """Time the checks, print the medians."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--suite", default="clutter")
    p.add_argument("--seed", type=int, default=4)
    p.add_argument("--checks", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--motions", type=int, default=0, help="also time this many motions, state by state and batched")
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
        motions = None
        if args.motions:
            rng = np.random.default_rng(1)
            draws = rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD, size=(200 * args.motions, 7))
            starts = np.array([q for q in draws if checker.valid(q)][:args.motions])
            motions = _motions(checker, starts, rng, args.repeats)
    finally:
        checker.close()
    print(f"{args.suite} {args.seed}: {statistics.median(costs_ms):.3f} ms per check (median of {args.repeats}; "
          f"runs {', '.join(f'{c:.3f}' for c in costs_ms)}), CPU {statistics.median(cpu_ms):.3f} ms per check, "
          f"mesh query in {mesh:.0%}")
    if motions is not None:
        print(f"{args.motions} motions ({motions[2]} states checked): CPU {motions[0]:.4f} ms per state one by one, "
              f"{motions[1]:.4f} ms batched (first_invalid)")


if __name__ == "__main__":
    main()
