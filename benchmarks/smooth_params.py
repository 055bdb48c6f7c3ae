"""boundary-following-smooth's trade-off: filter bandwidth and acceleration cap vs effort and path.

    python benchmarks/smooth_params.py [--trials 20]

Seed suite, torque actuation, dls. Per (smoothing_bandwidth [rad/s], max_accel [m/s^2]):
reached, median effort_dynamic [N²m²s], jerk_ee [m²/s⁵], path ratio, min EE clearance [m].
"""

from __future__ import annotations

import argparse
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from armbug import run_trial, seed_scenario

SETTINGS = ((None, None), (10.0, 1.0), (15.0, 2.0), (20.0, 3.0), (30.0, 5.0), (60.0, 10.0))
"""(bandwidth, acceleration cap); (None, None) is boundary-following itself."""


def one(job: tuple[float | None, float | None, int]) -> dict[str, Any]:
    w, a, seed = job
    if w is None:
        r = run_trial(seed_scenario(seed), planner="boundary-following", actuation="torque")
    else:
        r = run_trial(seed_scenario(seed), planner="boundary-following-smooth", actuation="torque",
                      planner_params={"smoothing_bandwidth": w, "max_accel": a})
    return {"key": (w, a), "status": r.status, **r.metrics}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    jobs = [(w, a, s) for w, a in SETTINGS for s in range(args.trials)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs, chunksize=4))
    print(f"seed 0-{args.trials - 1}, torque actuation, dls, {args.workers} workers\n")
    print("| planner | bandwidth [rad/s] | max_accel [m/s²] | reached | effort_dynamic | jerk_ee | path ratio "
          "| min EE clr [m] |\n|---|---|---|---|---|---|---|---|")
    for w, a in SETTINGS:
        g = [r for r in rows if r["key"] == (w, a)]
        name = "boundary-following" if w is None else "boundary-following-smooth"
        med = {k: statistics.median(r[k] for r in g) for k in ("effort_dynamic", "jerk_ee", "path_ratio")}
        print(f"| {name} | {w or '-'} | {a or '-'} | {sum(r['status'] == 'reached' for r in g)}/{len(g)} | "
              f"{med['effort_dynamic']:.4g} | {med['jerk_ee']:.4g} | {med['path_ratio']:.3f} | "
              f"{min(r['min_clearance_ee'] for r in g):.3f} |")


if __name__ == "__main__":
    main()
