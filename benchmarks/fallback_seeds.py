"""Which trials of a suite fall back (arm-aware/qp): each trial run until its first fallback call.

    python benchmarks/fallback_seeds.py --suite clutter-hard --seeds 0-49 [--arm-clearance 0.05] [--look-only]

Runs `armbug run --suite S --seed N --planner arm-aware --controller qp --arm-clearance D`'s
trial for each seed, stopped at the supervisor's first call of the global fallback (the reactive
phase before it is the whole trial's, bit for bit). Prints one line per seed -- `fallback at T s`,
or the status, path / straight and smallest arm clearance of a trial that never falls back --
and last the comma-separated fallback seeds, for `clutter_table.py --seeds`. A trial that never
falls back runs none of the fallback's code, so its line is its full result. A trial whose
look at the start (`ArmAwareSupervisor._look_at_start`) tracks a plan at once prints `planned at
start` (it never calls the fallback). `--look-only`: each trial is stopped right after that look
(at its first step), printing `planned at start` or `reactive` -- a reactive one then runs the
reactive layer exactly as without the look (the look moves nothing).
"""

from __future__ import annotations

import argparse

import numpy as np

from armbug.core.scenario import make_scenario
from armbug.supervisors import arm_aware
from armbug.trial import run_trial


class FellBack(Exception):
    """Raised at the first fallback call, with the trial time [s]."""


class Looked(Exception):
    """Raised right after the look at the start, with whether it adopted a plan."""


def _stop(self: arm_aware.ArmAwareSupervisor, q_rad: np.ndarray) -> None:
    raise FellBack(self.time_s)


_look = arm_aware.ArmAwareSupervisor._look_at_start


def _look_and_stop(self: arm_aware.ArmAwareSupervisor, x_world: np.ndarray, q_rad: np.ndarray,
                   goal_m: float) -> None:
    _look(self, x_world, q_rad, goal_m)
    raise Looked(self.tracker is not None)


def seeds_of(text: str) -> list[int]:
    """'0-49' or '3,15,28' -> the seeds."""
    if "-" in text:
        first, last = (int(v) for v in text.split("-"))
        return list(range(first, last + 1))
    return [int(v) for v in text.split(",")]


def main() -> None:
    """Run each seed to its first fallback; print the lines and the fallback seeds."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--suite", default="clutter-hard")
    p.add_argument("--seeds", default="0-49")
    p.add_argument("--arm-clearance", type=float, default=0.05)
    p.add_argument("--look-only", action="store_true", help="stop each trial after the look at the start")
    args = p.parse_args()
    arm_aware.ArmAwareSupervisor._fallback = _stop  # type: ignore[method-assign]
    if args.look_only:
        arm_aware.ArmAwareSupervisor._look_at_start = _look_and_stop  # type: ignore[method-assign]
    fell = []
    for seed in seeds_of(args.seeds):
        try:
            result = run_trial(make_scenario(args.suite, seed), planner="arm-aware", controller="qp",
                               controller_params={"arm_clearance": args.arm_clearance}, seed=seed)
        except FellBack as stop:
            fell.append(seed)
            print(f"{args.suite} {seed}: fallback at {stop.args[0]:.2f} s", flush=True)
            continue
        except Looked as look:
            if look.args[0]:
                fell.append(seed)
            print(f"{args.suite} {seed}: {'planned at start' if look.args[0] else 'reactive'}", flush=True)
            continue
        m = result.metrics
        if m.get("planned_at_start"):
            fell.append(seed)
        how = "planned at start" if m.get("planned_at_start") else "no fallback"
        print(f"{args.suite} {seed}: {result.status}, {how}, path / straight {m.get('straight_ratio')}, "
              f"min arm clearance {m.get('min_clearance_arm'):.4f} m", flush=True)
    print("fallback seeds: " + ",".join(str(s) for s in fell))


if __name__ == "__main__":
    main()
