"""Whether PyBullet's constraint solver has converged at its default iteration count on the iiwa.

    python benchmarks/solver_iterations.py [--steps 2000] [--iterations 5,10,20,30,49] [--json]

Drives the dynamic iiwa (velocity motors, as every trial does) with the same smooth
joint-velocity command for `--steps` steps at PyBullet's default `numSolverIterations` and at
each of `--iterations`, and prints the largest joint-position difference [rad] from the
default's trajectory, and the cost of a `stepSimulation` [us] at each count. If fewer
iterations gave the same trajectory they would be a free speed-up; a difference means the
physics changes with the count.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from armbug.core import iiwa
from armbug.core.scenario import seed_scenario
from armbug.robots import ArmSimulation
from armbug.robots._pybullet import pb

COMMAND_AMPLITUDE_RAD_S = 0.8
"""Peak joint speed of the command [rad/s] (below every joint's limit)."""
COMMAND_RATE_PER_STEP = 0.01
"""The command's phase advance per step [rad]; joint j is offset by j rad."""


def trajectory(iterations: int | None, steps: int) -> tuple[np.ndarray, float]:
    """Joint positions (steps, 7) [rad] under the command, and the median stepSimulation [us];
    `iterations` None: PyBullet's default count."""
    sim = ArmSimulation(seed_scenario(0).obstacles)
    cid = sim.client_id
    default = pb.getPhysicsEngineParameters(physicsClientId=cid)["numSolverIterations"]
    try:
        if iterations is not None:
            pb.setPhysicsEngineParameter(numSolverIterations=iterations, physicsClientId=cid)
        sim.reset(iiwa.HOME_Q_RAD)
        q, step_ns = [], []
        for i in range(steps):
            start = time.perf_counter_ns()
            sim.step(COMMAND_AMPLITUDE_RAD_S * np.sin(COMMAND_RATE_PER_STEP * i + np.arange(iiwa.NUM_JOINTS)))
            step_ns.append(time.perf_counter_ns() - start)
            q.append(sim.joint_positions_rad())
    finally:
        pb.setPhysicsEngineParameter(numSolverIterations=default, physicsClientId=cid)   # the world is reused
        sim.close()
    return np.array(q), float(np.median(step_ns)) / 1000.0


def measure(steps: int, counts: list[int]) -> dict[str, Any]:
    reference, reference_us = trajectory(None, steps)
    rows = {}
    for count in counts:
        q, step_us = trajectory(count, steps)
        rows[str(count)] = {"max_joint_difference_rad": float(np.abs(q - reference).max()), "step_us": step_us}
    return {"steps": steps, "default_step_us": reference_us, "iterations": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--iterations", default="5,10,20,30,49")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = measure(args.steps, [int(c) for c in args.iterations.split(",")])
    if args.json:
        print(json.dumps(result))
        return
    print(f"{args.steps} steps; the default count's step (sim.step, motor command included): "
          f"{result['default_step_us']:.1f} us")
    for count, row in result["iterations"].items():
        print(f"  {count:>3} iterations: max |q - q_default| {row['max_joint_difference_rad']:.2e} rad, "
              f"step {row['step_us']:.1f} us")


if __name__ == "__main__":
    main()
