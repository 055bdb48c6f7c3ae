"""Median cost of one control step (planner + link distances + controller; the state read and
the physics step excluded) and trials per second on the seed suite.

    python benchmarks/control_step.py [--controller dls|qp] [--suite seed|clutter]
                                      [--steps 20000] [--trials 20] [--json]

The step is timed along real trajectories (boundary-following, dynamic sim), exactly as the
trial loop runs it: `distances` is what the QP needs -- the link-obstacle pairs from the
controller's link model (default: the conservative capsules, robots/link_capsules.py) and the
EE point's clearances (for DLS the trial loop measures distances only for the record, so they
are not part of its step; the record's mesh distances are not part of either step);
`controller` includes building its input.
Each part is timed with time.perf_counter_ns and the median reported [us]. --json prints one
JSON object: step_us, parts, cores, trials_per_s ({"1": ..., "<cores>": ...}), and the setup.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from armbug import seed_scenario
from armbug.control import ControlInput, make_controller
from armbug.core.scenario import make_scenario
from armbug.planners import make_planner
from armbug.robots import ArmSimulation
from armbug.robots.ik import raise_arm_clearance, solve_position_ik
from armbug.trial import run_trial

STEPS_PER_SCENARIO = 720
"""~3 s simulated: about one trial's worth per scenario."""


def _setup(suite: str, seed: int, controller_name: str) -> tuple[Any, ...]:
    scenario = make_scenario(suite, seed)
    sim = ArmSimulation(scenario.obstacles, "dynamic")
    sim.reset(solve_position_ik(sim, scenario.start, "start"))
    planner = make_planner("boundary-following", scenario.target, scenario.d_min,
                           robot_base_world=sim.base_world)
    planner.reset(np.random.default_rng(seed))
    controller = make_controller(controller_name)
    clearance = controller.start_clearance_m()
    if clearance is not None:
        sim.reset(raise_arm_clearance(sim, sim.joint_positions_rad(), scenario.start, clearance))
    return scenario, sim, planner, controller


def time_control_step(steps: int, controller_name: str, suite: str) -> dict[str, list[int]]:
    """Per-step costs [ns] of each part along real trajectories."""
    parts: dict[str, list[int]] = {"state": [], "planner": [], "distances": [], "controller": []}
    done, seed = 0, 0
    while done < steps:
        scenario, sim, planner, controller = _setup(suite, seed, controller_name)
        radius = controller.proximity_radius_m()
        needs = controller.needs_proximity
        query = (sim.capsule_proximity_arrays if controller.proximity_model() == "capsules"
                 else sim.arm_proximity_arrays)
        for _ in range(min(STEPS_PER_SCENARIO, steps - done)):
            t0 = time.perf_counter_ns()
            x = sim.ee_position_world()
            jac = sim.ee_jacobian_world()
            axes = sim.ee_angular_jacobian_world()
            q = sim.joint_positions_rad()
            t1 = time.perf_counter_ns()
            out = planner.plan(x, sim.obstacles)
            t2 = time.perf_counter_ns()
            if needs:
                batch = query(radius)
                ee_clearances = [o.distance_and_normal(x) for o in sim.obstacles]
                velocities = [o.velocity_world for o in sim.obstacles]
            t3 = time.perf_counter_ns()
            inp = ControlInput(q, jac, out.v_des_world, sim.timestep_s)
            if needs:
                inp.proximity_batch = batch
                inp.obstacle_velocities = velocities
                inp.ee_clearances = ee_clearances
                inp.d_min = scenario.d_min
                inp.ee_angular_jacobian = axes
                inp.ee_position_world = x
            qd = controller.compute(inp).qd_rad_s
            t4 = time.perf_counter_ns()
            sim.step(qd)
            for name, dt in (("state", t1 - t0), ("planner", t2 - t1), ("distances", t3 - t2),
                             ("controller", t4 - t3)):
                parts[name].append(dt)
            done += 1
        sim.close()
        seed += 1
    return parts


def _one_trial(job: tuple[int, str]) -> str:
    seed, controller = job
    return run_trial(seed_scenario(seed), planner="boundary-following", sim="dynamic",
                     controller=controller).status


def trials_per_second(trials: int, workers: int, controller: str) -> float:
    """Seed-suite trials (seeds 0..trials-1) per second of wall time with `workers` processes."""
    jobs = [(s, controller) for s in range(trials)]
    start = time.perf_counter()
    if workers == 1:
        for job in jobs:
            _one_trial(job)
    else:
        with ProcessPoolExecutor(workers) as pool:
            list(pool.map(_one_trial, jobs))
    return trials / (time.perf_counter() - start)


def measure(controller: str, suite: str, steps: int, trials: int) -> dict[str, Any]:
    """Everything the script reports, as one JSON-ready dict (times in us)."""
    cores = os.cpu_count() or 1
    raw = time_control_step(steps, controller, suite)
    step = [a + b + c for a, b, c in zip(raw["planner"], raw["distances"], raw["controller"])]
    parts = {name: statistics.median(v) / 1000.0 for name, v in raw.items()}
    rates = {str(w): trials_per_second(trials, w, controller) for w in sorted({1, cores})}
    return {"controller": controller, "suite": suite, "planner_name": "boundary-following",
            "sim": "dynamic", "steps": steps, "step_us": statistics.median(step) / 1000.0,
            "step_mean_us": statistics.fmean(step) / 1000.0, "parts": parts, "cores": cores,
            "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cores,
            "trials": trials, "trials_per_s": rates}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--controller", choices=["dls", "qp"], default="dls")
    parser.add_argument("--suite", choices=["seed", "clutter"], default="seed")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    result = measure(args.controller, args.suite, args.steps, args.trials)
    if args.json:
        print(json.dumps(result))
        return
    print(f"cores: {result['cores']}")
    print(f"control step, median over {args.steps} steps (boundary-following + {args.controller}, "
          f"{args.suite} suite, dynamic sim):")
    for name, value in result["parts"].items():
        print(f"  {name:12s} {value:7.1f} us" + ("   (not in the step)" if name == "state" else ""))
    print(f"  {'step':12s} {result['step_us']:7.1f} us   (planner + distances + controller)")
    for workers, rate in result["trials_per_s"].items():
        print(f"seed-suite trials per second ({args.controller}), {workers} worker(s): {rate:.2f}")


if __name__ == "__main__":
    main()
