"""Chattering under sensing noise: mode switches of boundary-following with and without the
fat guard, on raw measurements and through the sensing filter.

    python benchmarks/chattering.py [--trials 50] [--sim kinematic]

Raw measurements are what the write-up's remark is about (noise can make the automaton
jitter between its modes); `armbug run --noise` uses the filtered estimate (armbug.sensing).
"""

from __future__ import annotations

import argparse
import os
import statistics
from concurrent.futures import ProcessPoolExecutor

from armbug import seed_scenario
from armbug.core.sensing import FILTER_TIME_S
from armbug.trial import TrialConfig, run_trial_config

SIGMAS_M = (0.005, 0.01)
FAT_GUARDS_M = (0.0, 0.01, 0.03)
FILTERS_S = (0.0, FILTER_TIME_S)


def one(job: tuple[str, int, float, float, float]) -> tuple[tuple[float, float, float], str, int]:
    sim, seed, sigma, guard, tau = job
    config = TrialConfig(planner="boundary-following", sim=sim, noise=sigma, sensing_filter=tau,
                         planner_params={"fat_guard": guard})
    result = run_trial_config(seed_scenario(seed), config)
    return (sigma, guard, tau), result.status, result.metrics["mode_switches"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--sim", default="kinematic")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    jobs = [(args.sim, s, sigma, guard, tau) for sigma in SIGMAS_M for guard in FAT_GUARDS_M for tau in FILTERS_S
            for s in range(args.trials)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs, chunksize=4))
    print(f"boundary-following, seed suite x {args.trials}, {args.sim} sim")
    print(f"{'sigma [m]':>9s} {'fat guard [m]':>13s} {'sensing':>8s} {'reached':>8s} {'switches p50':>12s} "
          f"{'p90':>5s} {'max':>5s}")
    for sigma in SIGMAS_M:
        for guard in FAT_GUARDS_M:
            for tau in FILTERS_S:
                rs = [r for r in rows if r[0] == (sigma, guard, tau)]
                switches = sorted(r[2] for r in rs)
                p90 = switches[int(0.9 * (len(switches) - 1))]
                print(f"{sigma:9.3f} {guard:13.3f} {'filtered' if tau else 'raw':>8s} "
                      f"{sum(r[1] == 'reached' for r in rs):>5d}/{len(rs):<2d} {statistics.median(switches):12g} "
                      f"{p90:5d} {max(switches):5d}")


if __name__ == "__main__":
    main()
