"""What does a simulated second of the dynamic Husky cost, with the body clearance screened
(robots.husky: obstacles asked nearest first, only while a lower bound is below the best) and
with every obstacle asked each step (before)? Both in one process, alternated, CPU time.

    python benchmarks/husky_step_cost.py            # field-2d seed 29 (14 obstacles), 10 s simulated

Prints CPU seconds per simulated second for both, their ratio, the PyBullet closest-point
queries per step, and whether the two give the same body clearance at every step.
"""

from __future__ import annotations

import argparse
import math
import time

from armbug.core.scenario import make_scenario
from armbug.robots import husky as husky_sim
from armbug.robots._pybullet import pb
from armbug.trial import run_trial

SIM_TIME_S = 10.0
"""Simulated time per run [s]."""
REPEATS = 2
"""Runs of each variant, alternated."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=29, help="field-2d seed (default 29: 14 obstacles)")
    args = parser.parse_args()
    screened = husky_sim.HuskySimulation.body_clearance_m
    queries = {"n": 0}
    real_query = pb.getClosestPoints

    def counted(*a: object, **k: object) -> object:
        queries["n"] += 1
        return real_query(*a, **k)

    def every_obstacle(self: husky_sim.HuskySimulation) -> float:
        best = math.inf
        for body in self.obstacle_ids:
            for point in pb.getClosestPoints(self.robot_id, body, husky_sim.BODY_QUERY_M, physicsClientId=self._cid):
                best = min(best, float(point[8]))
        return best

    scenario = make_scenario("field-2d", args.seed)
    cost: dict[str, list[float]] = {"screened": [], "every obstacle": []}
    per_step: dict[str, float] = {}
    bodies: dict[str, object] = {}
    pb.getClosestPoints = counted
    try:
        for _ in range(REPEATS):
            for name, method in (("screened", screened), ("every obstacle", every_obstacle)):
                husky_sim.HuskySimulation.body_clearance_m = method          # type: ignore[method-assign]
                queries["n"] = 0
                start = time.process_time()
                result = run_trial(scenario, sim="dynamic", max_time=SIM_TIME_S)
                cost[name].append((time.process_time() - start) / result.metrics["time"])
                per_step[name] = queries["n"] / len(result.trajectory.t)
                bodies[name] = result.trajectory.d_body.tolist()
    finally:
        husky_sim.HuskySimulation.body_clearance_m = screened                  # type: ignore[method-assign]
        pb.getClosestPoints = real_query
    for name, values in cost.items():
        print(f"{name}: {min(values):.3f} CPU s per simulated s (best of {REPEATS}), "
              f"{per_step[name]:.2f} closest-point queries per step")
    print(f"ratio screened / every obstacle: {min(cost['screened']) / min(cost['every obstacle']):.2f}")
    print(f"same body clearance at every step: {bodies['screened'] == bodies['every obstacle']}")


if __name__ == "__main__":
    main()
