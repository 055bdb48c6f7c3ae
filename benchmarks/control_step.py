"""Median cost of one control step (state read + planner + controller, no physics step) and
trials per second on the seed suite.

    python benchmarks/control_step.py [--controller dls|qp] [--steps 20000] [--trials 20]

For the QP controller the step also queries every link's distance to the obstacles
(`distances`: PyBullet getClosestPoints), which the controller needs; the QP part includes
the Jacobians at the closest points and the solve.

Prints the machine's core count with the figures. Each part is timed over many steps with
time.perf_counter_ns and the median reported (the README quotes this script).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from armbug import seed_scenario
from armbug.control import ControlInput, make_controller
from armbug.planners import make_planner
from armbug.robots import ArmSimulation
from armbug.robots.ik import raise_arm_clearance, solve_position_ik
from armbug.trial import run_trial


def time_control_step(steps: int, controller_name: str = "dls",
                      planner_name: str = "boundary-following") -> dict[str, float]:
    """Per-step medians [us] measured along real seed-scenario trajectories (dynamic sim)."""
    parts: dict[str, list[int]] = {"state": [], "planner": [], "distances": [], "controller": []}
    done = 0
    seed = 0
    while done < steps:
        scenario = seed_scenario(seed)
        sim = ArmSimulation(scenario.obstacles, "dynamic")
        sim.reset(solve_position_ik(sim, scenario.start, "start"))
        planner = make_planner(planner_name, scenario.target, scenario.d_min)
        planner.reset(np.random.default_rng(seed))
        controller = make_controller(controller_name)
        if controller.start_clearance_m() is not None:
            sim.reset(raise_arm_clearance(sim, sim.joint_positions_rad(), scenario.start,
                                          controller.start_clearance_m()))
        for _ in range(720):  # ~3 s: one trial's worth
            t0 = time.perf_counter_ns()
            x = sim.ee_position_world()
            jac = sim.ee_jacobian_world()
            q = sim.joint_positions_rad()
            t1 = time.perf_counter_ns()
            out = planner.plan(x, sim.obstacles)
            t2 = time.perf_counter_ns()
            inp = ControlInput(q, jac, out.v_des_world, sim.timestep_s)
            if controller.needs_proximity:
                inp.proximities = sim.arm_proximities(controller.proximity_radius_m())
                inp.point_jacobians = sim.point_jacobians_at_world
                inp.obstacle_velocities = [o.velocity_world for o in sim.obstacles]
                inp.ee_clearances = [o.distance_and_normal(x) for o in sim.obstacles]
                inp.d_min = scenario.d_min
            t3 = time.perf_counter_ns()
            qd = controller.compute(inp).qd_rad_s
            t4 = time.perf_counter_ns()
            sim.step(qd)
            parts["state"].append(t1 - t0)
            parts["planner"].append(t2 - t1)
            parts["distances"].append(t3 - t2)
            parts["controller"].append(t4 - t3)
            done += 1
        sim.close()
        seed += 1
    out = {k: statistics.median(v) / 1000.0 for k, v in parts.items()}
    step = [b + c + d for b, c, d in zip(parts["planner"], parts["distances"], parts["controller"])]
    out["planner+distances+controller"] = statistics.median(step) / 1000.0
    out["all, with the state read"] = statistics.median(
        [a + b for a, b in zip(parts["state"], step)]) / 1000.0
    return out


def _one_trial(job: tuple[int, str]) -> str:
    seed, controller = job
    return run_trial(seed_scenario(seed), planner="boundary-following", sim="dynamic", controller=controller).status


def trials_per_second(trials: int, workers: int, controller: str) -> float:
    jobs = [(s, controller) for s in range(trials)]
    start = time.perf_counter()
    if workers == 1:
        for job in jobs:
            _one_trial(job)
    else:
        with ProcessPoolExecutor(workers) as pool:
            list(pool.map(_one_trial, jobs))
    return trials / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=["dls", "qp"], default="dls")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    print(f"cores: {cores}")
    step = time_control_step(args.steps, args.controller)
    print(f"control step, median over {args.steps} steps (boundary-following + {args.controller}, dynamic sim):")
    for name, value in step.items():
        print(f"  {name:20s} {value:7.1f} us")
    for workers in sorted({1, cores}):
        rate = trials_per_second(args.trials, workers, args.controller)
        print(f"seed-suite trials per second, boundary-following + {args.controller}, dynamic sim, "
              f"{workers} worker(s): {rate:.2f}")


if __name__ == "__main__":
    main()
