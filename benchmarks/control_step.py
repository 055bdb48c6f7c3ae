"""Median cost of one control step (planner + link distances + controller; the state read and
the physics step excluded) and trials per second on the seed suite.

    python benchmarks/control_step.py [--controller dls|qp] [--suite seed|clutter]
                                      [--steps 20000] [--trials 60] [--rounds 3] [--json]

The step is timed along real trajectories (boundary-following, dynamic sim), exactly as the
trial loop runs it: `distances` is the EE point's distance and normal to every obstacle (which
the planner reads, and the QP) and, for the QP, the link-obstacle pairs from the controller's
link model (default: the conservative capsules, robots/capsule_distances.py: Pinocchio + coal;
the record's mesh distances are not part of the step); `planner` is the plan from them;
`controller` includes building its input.
Each part is timed with time.perf_counter_ns and the median reported [us]. --json prints one
JSON object: step_us, parts, cores, trials_per_s ({"1": ..., "<cores>": ...}, medians over
the rounds), trials_cpu_s (the workers' CPU seconds in those trials, same keys, medians),
trials_per_s_rounds (every round's rates), loadavg_1min (before the trials), and the setup.

trials_per_s: seed-suite trials (seeds 0..N-1, boundary-following, dynamic sim, the chosen
controller, the bench's other defaults) per second of wall time on a process pool of 1 and of
all cores. Both pools are started and each worker warmed by one short trial before the clock
starts (a sweep starts its pool once; what is timed is the steady state, not process start-up
or imports); the clock runs from handing out the first trial to the last result. Each trial
goes through the sweep's worker entry point (experiments.executor.execute_payload: compact
payload in, compact result row out, no trajectory written). The ratio of the two rates is
the scaling; on a shared machine, run it when nothing else runs (it counts wall time). The
1-worker and all-core runs alternate for --rounds rounds and each rate is the median of its
rounds, so a drift of the machine's speed during the run (this VM's moves by 10-20 % within
minutes) does not fall on one side of the ratio only.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from armbug.control import ControlInput, make_controller
from armbug.core.config import TrialConfig, TrialSpec
from armbug.core.scenario import make_scenario
from armbug.experiments.executor import execute_payload
from armbug.experiments.schedule import longest_first
from armbug.planners import make_planner
from armbug.robots import ArmSimulation
from armbug.robots.ik import raise_arm_clearance, solve_position_ik

DEFAULT_TRIALS = 60
"""Timed trials per worker count: ~6 s of work on one core, so the end-of-run tail (on average
half a trial idle on one worker) is ~2 % of the 2-worker time."""
DEFAULT_ROUNDS = 3
"""Alternated rounds of the trials-per-second runs (each rate: the median of its rounds)."""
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
        capsules = controller.proximity_model() == "capsules"
        for _ in range(min(STEPS_PER_SCENARIO, steps - done)):
            t0 = time.perf_counter_ns()
            x = sim.ee_position_world()
            jac = sim.ee_jacobian_world()
            axes = sim.ee_angular_jacobian_world()
            q = sim.joint_positions_rad()
            t1 = time.perf_counter_ns()
            x_floats = x.tolist()
            ee_clearances = [o.distance_and_normal_floats(x_floats) for o in sim.obstacles]
            if needs:
                rows = sim.capsule_proximity_rows(radius) if capsules else None
                batch = None if capsules else sim.arm_proximity_arrays(radius)
                velocities = [o.velocity_world for o in sim.obstacles]
            t2 = time.perf_counter_ns()
            out = planner.plan(x, sim.obstacles, ee_clearances)
            t3 = time.perf_counter_ns()
            inp = ControlInput(q, jac, out.v_des_world, sim.timestep_s)
            if needs:
                inp.proximity_rows, inp.proximity_batch = rows, batch
                inp.obstacle_velocities = velocities
                inp.ee_clearances = ee_clearances
                inp.d_min = scenario.d_min
                inp.ee_angular_jacobian = axes
                inp.ee_position_world = x
            qd = controller.compute(inp).qd_rad_s
            t4 = time.perf_counter_ns()
            sim.step(qd)
            for name, dt in (("state", t1 - t0), ("distances", t2 - t1), ("planner", t3 - t2),
                             ("controller", t4 - t3)):
                parts[name].append(dt)
            done += 1
        sim.close()
        seed += 1
    return parts


WARMUP_MAX_TIME_S = 0.5
"""Simulated time [s] of each worker's warm-up trial (imports, first PyBullet world, first-call
caches), run before the clock starts."""
TRIAL_TIMEOUT_S = 300.0
"""Wall-clock budget of one timed trial [s], as the sweep's default."""


def _seed_specs(trials: int, controller: str) -> list[TrialSpec]:
    """Seed-suite seeds 0..trials-1, boundary-following, dynamic sim, the bench's other defaults."""
    config = TrialConfig(planner="boundary-following", sim="dynamic", controller=controller)
    return [TrialSpec("seed", seed, config) for seed in range(trials)]


def _warm_worker(controller: str) -> None:
    """A pool worker's start: one short trial, so the timed trials find a warm process."""
    warm = _seed_specs(1, controller)[0]
    execute_payload(TrialSpec("seed", 0, replace(warm.config, max_time=WARMUP_MAX_TIME_S)).to_payload(),
                    TRIAL_TIMEOUT_S, None)


def timed_trials(trials: int, workers: int, controller: str) -> tuple[float, float]:
    """Seed-suite trials (seeds 0..trials-1) per second of wall time on a pool of `workers` processes.

    The pool is started and every worker warmed (one short trial) before the clock starts, as a
    sweep starts its pool once; the clock then runs from handing out the first trial to the last
    result. Each trial goes through the sweep's worker entry point (experiments.executor
    .execute_payload: the compact payload in, the compact result row out, no trajectory written),
    in the sweep's longest-first order (experiments.schedule; for one planner, seed order).
    Returns (trials per second, CPU seconds the workers spent in the timed trials): on a machine
    where nothing else runs the CPU time is about workers x wall time; far less means the
    workers were waiting for cores that other processes held."""
    specs = longest_first(_seed_specs(trials, controller))
    with ProcessPoolExecutor(workers, initializer=_warm_worker, initargs=(controller,)) as pool:
        list(pool.map(_ready, range(workers)))            # every worker started and warmed
        start = time.perf_counter()
        results = list(pool.map(_run_payload, [s.to_payload() for s in specs]))
        elapsed = time.perf_counter() - start
    if any(status == "error" for status, _ in results):
        raise RuntimeError(f"a timed trial failed: {results}")
    return trials / elapsed, sum(cpu for _, cpu in results)


def _ready(_: int) -> bool:
    """A job that returns once its worker has run its initializer."""
    return True


def _run_payload(payload: dict[str, Any]) -> tuple[str, float]:
    """One timed trial in a worker: its status and the CPU time it took [s]."""
    cpu_start = time.process_time()
    status = str(execute_payload(payload, TRIAL_TIMEOUT_S, None)["status"])
    return status, time.process_time() - cpu_start


def measure(controller: str, suite: str, steps: int, trials: int, rounds: int = 1) -> dict[str, Any]:
    """Everything the script reports, as one JSON-ready dict (times in us)."""
    cores = os.cpu_count() or 1
    raw = time_control_step(steps, controller, suite)
    step = [a + b + c for a, b, c in zip(raw["planner"], raw["distances"], raw["controller"])]
    parts = {name: statistics.median(v) / 1000.0 for name, v in raw.items()}
    load_before = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    counts = [str(w) for w in sorted({1, cores})]
    runs: dict[str, list[tuple[float, float]]] = {w: [] for w in counts}
    for _ in range(rounds):                          # 1 worker, all cores, 1 worker, ...
        for w in counts:
            runs[w].append(timed_trials(trials, int(w), controller))
    rates = {w: statistics.median(rate for rate, _ in runs[w]) for w in counts}
    timed = {w: (rates[w], statistics.median(cpu for _, cpu in runs[w])) for w in counts}
    return {"controller": controller, "suite": suite, "planner_name": "boundary-following",
            "sim": "dynamic", "steps": steps, "step_us": statistics.median(step) / 1000.0,
            "step_mean_us": statistics.fmean(step) / 1000.0, "parts": parts, "cores": cores,
            "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cores,
            "trials": trials, "rounds": rounds, "trials_per_s": rates,
            "trials_per_s_rounds": {w: [rate for rate, _ in runs[w]] for w in counts},
            "trials_cpu_s": {w: cpu for w, (_, cpu) in timed.items()},
            "loadavg_1min": load_before}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--controller", choices=["dls", "qp"], default="dls")
    parser.add_argument("--suite", choices=["seed", "clutter"], default="seed")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--trials", type=int, default=DEFAULT_TRIALS,
                        help=f"timed seed-suite trials per worker count (default {DEFAULT_TRIALS})")
    parser.add_argument("--rounds", type=int, default=DEFAULT_ROUNDS,
                        help=f"alternated rounds of the 1-worker and all-core runs (default {DEFAULT_ROUNDS})")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    result = measure(args.controller, args.suite, args.steps, args.trials, args.rounds)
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
        cpu = result["trials_cpu_s"][workers]
        print(f"seed-suite trials per second ({args.controller}), {workers} worker(s): {rate:.2f} "
              f"(median of {result['rounds']} rounds; {cpu:.1f} s of worker CPU for {result['trials']} trials)")


if __name__ == "__main__":
    main()
