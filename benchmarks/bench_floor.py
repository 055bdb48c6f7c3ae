"""How much of `armbug bench`'s time PyBullet itself takes: the floor under the main job.

    python benchmarks/bench_floor.py [--planners A,B,...] [--seed-trials 50] [--wide-trials 10]
                                     [--json]

Runs the bench's trials (its default planners, suites and configuration; controller dls,
dynamic sim) one after the other in this process, with every pybullet function the trials
call wrapped in a timer, and reports per control step: the whole step [us], the time inside
pybullet by function [us] (the timers' own cost, measured on a no-op, subtracted from both), and
what is left (armbug's own Python and numpy). From those, `floor_wall_s`: the wall time the
whole bench would take on `cores` cores if armbug's own code cost nothing -- the physics and
the queries the record needs alone (steps x pybullet us per step / cores).

Nothing about the trials changes: the wrappers call the same functions with the same
arguments, so statuses and metrics are the bench's.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from armbug.cli.bench import DEFAULT_PLANNERS
from armbug.core.config import TrialConfig
from armbug.experiments.bench import bench_specs
from armbug.experiments.executor import run_armbug_trial
from armbug.robots._pybullet import pb

OVERHEAD_CALLS = 200_000
"""Calls of a wrapped no-op to measure one timer's own cost."""


def _timed(name: str, fn: Callable[..., Any], ns: dict[str, int], calls: dict[str, int]) -> Callable[..., Any]:
    """fn, adding each call's duration [ns] to ns[name] and counting it in calls[name]."""
    clock = time.perf_counter_ns

    def timed(*args: Any, **kwargs: Any) -> Any:
        start = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            ns[name] += clock() - start
            calls[name] += 1
    return timed


class PybulletTimers:
    """Wraps every public pybullet function in a perf_counter_ns timer; `restore` undoes it."""

    def __init__(self) -> None:
        self.ns: dict[str, int] = defaultdict(int)
        self.calls: dict[str, int] = defaultdict(int)
        self._saved: dict[str, Callable[..., Any]] = {}
        for name in dir(pb):
            original = getattr(pb, name)
            if name.startswith("_") or not callable(original) or isinstance(original, type):
                continue
            self._saved[name] = original
            setattr(pb, name, _timed(name, original, self.ns, self.calls))

    def restore(self) -> None:
        for name, fn in self._saved.items():
            setattr(pb, name, fn)


def timer_overhead_ns() -> tuple[float, float]:
    """One timed call's own cost [ns] (median of 5 runs on a no-op): (what the timer adds to
    the caller's time, what it adds to the time it measures inside)."""
    ns: dict[str, int] = defaultdict(int)
    calls: dict[str, int] = defaultdict(int)
    bare: Callable[..., None] = lambda *a, **k: None   # noqa: E731 - the same call without the timer
    noop = _timed("noop", bare, ns, calls)
    added, inside = [], []
    for _ in range(5):
        ns["noop"] = 0
        start = time.perf_counter_ns()
        for _ in range(OVERHEAD_CALLS):
            noop(1, physicsClientId=0)
        wrapped = time.perf_counter_ns() - start
        start = time.perf_counter_ns()
        for _ in range(OVERHEAD_CALLS):
            bare(1, physicsClientId=0)
        added.append((wrapped - (time.perf_counter_ns() - start)) / OVERHEAD_CALLS)
        inside.append(ns["noop"] / OVERHEAD_CALLS)
    return max(0.0, statistics.median(added)), statistics.median(inside)


def measure(planners: list[str], seed_trials: int, wide_trials: int) -> dict[str, Any]:
    """Run the trials with the timers; everything the script reports (times in us and s)."""
    specs = bench_specs(planners, {"seed": seed_trials, "wide": wide_trials}, TrialConfig())
    added_ns, inside_ns = timer_overhead_ns()
    timers = PybulletTimers()
    steps = 0
    try:
        start = time.perf_counter()
        for spec in specs:
            _, metrics, trajectory = run_armbug_trial(spec)
            steps += len(trajectory)
        total_s = time.perf_counter() - start
    finally:
        timers.restore()
    inside = {name: (ns - inside_ns * timers.calls[name]) / 1000.0 / steps
              for name, ns in sorted(timers.ns.items(), key=lambda kv: -kv[1])}
    pybullet_us = sum(inside.values())
    cores = os.cpu_count() or 1
    step_us = total_s * 1e6 / steps - added_ns * sum(timers.calls.values()) / 1000.0 / steps
    return {"trials": len(specs), "steps": steps, "cores": cores, "step_us": step_us,
            "pybullet_us": pybullet_us, "armbug_us": step_us - pybullet_us,
            "pybullet_by_function_us": {k: round(v, 2) for k, v in inside.items() if v >= 0.05},
            "calls_per_step": {k: round(timers.calls[k] / steps, 2) for k in inside if inside[k] >= 0.05},
            "timer_overhead_ns": {"added": added_ns, "inside": inside_ns},
            "floor_wall_s": steps * pybullet_us * 1e-6 / cores,
            "serial_wall_s": steps * step_us * 1e-6 / cores}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--planners", default=DEFAULT_PLANNERS)
    parser.add_argument("--seed-trials", type=int, default=50)
    parser.add_argument("--wide-trials", type=int, default=10)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    result = measure(args.planners.split(","), args.seed_trials, args.wide_trials)
    if args.json:
        print(json.dumps(result))
        return
    print(f"{result['trials']} trials, {result['steps']} control steps, {result['cores']} cores")
    print(f"per step: {result['step_us']:.1f} us = pybullet {result['pybullet_us']:.1f} + armbug "
          f"{result['armbug_us']:.1f}")
    for name, us in result["pybullet_by_function_us"].items():
        print(f"  {name:32s} {us:6.2f} us  ({result['calls_per_step'][name]} calls per step)")
    print(f"the bench's steps on {result['cores']} cores: {result['serial_wall_s']:.1f} s of work per core, "
          f"{result['floor_wall_s']:.1f} s of it inside pybullet")


if __name__ == "__main__":
    main()
