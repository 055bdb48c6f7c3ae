"""Where does boundary following spend its effort? Time windows of effort_dynamic and jerk_ee.

    python benchmarks/effort_breakdown.py [--trials 20] [--planner boundary-following]
                                          [--actuation torque] [--controller dls] [--window 0.05]

Runs the seed suite and splits each trial's integrands, ‖τ − g(q)‖² (effort_dynamic) and
‖x⃛‖² (jerk_ee), into windows of ±--window [s] round: the start, the entry corner (the first
switch to FOLLOW_BOUNDARY), the switch back to GO_TO_GOAL, the arrival (the last window),
and the rest (following the boundary and going to the goal); a sample belongs to the first
of these windows that covers it (a start window overlaps an early entry: keep --window small:
each jump is one step). Prints the median share of
each window over the trials, and the commanded path's own jerk (from v_des, the planner)
against the executed one (the controller and actuation add the difference).
"""

from __future__ import annotations

import argparse
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from armbug import run_trial, seed_scenario

WINDOWS = ("start", "entry", "switch back", "arrival", "rest")


def _window_masks(t: np.ndarray, mode: np.ndarray, half_s: float) -> dict[str, np.ndarray]:
    """Boolean masks over the samples (the earlier windows win where they overlap)."""
    switches = np.flatnonzero(np.diff(mode)) + 1
    entry = [k for k in switches if mode[k] == 1]
    back = [k for k in switches if mode[k] == 0]
    taken = np.zeros(t.size, dtype=bool)
    masks: dict[str, np.ndarray] = {}
    centres = {"start": [t[0]], "entry": [t[k] for k in entry[:1]], "switch back": [t[k] for k in back[-1:]],
               "arrival": [t[-1]]}
    for name, times in centres.items():
        m = np.zeros(t.size, dtype=bool)
        for c in times:
            m |= np.abs(t - c) <= half_s
        masks[name] = m & ~taken
        taken |= m
    masks["rest"] = ~taken
    return masks


def _jerk_sq(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    dt = float(t[1] - t[0])
    j = np.zeros(t.size)
    j[1:-2] = np.sum((np.diff(x, n=3, axis=0) / dt**3) ** 2, axis=1)
    return j


def one(job: tuple[int, str, str, str, float]) -> dict[str, Any]:
    seed, planner, actuation, controller, half_s = job
    r = run_trial(seed_scenario(seed), planner=planner, controller=controller, actuation=actuation)
    tr = r.trajectory
    masks = _window_masks(tr.t, tr.mode, half_s)
    dyn = np.sum((tr.tau - tr.tau_gravity) ** 2, axis=1)
    dyn[-1] = 0.0
    jerk = _jerk_sq(tr.t, tr.x)
    cmd_jerk = np.zeros(tr.t.size)                              # v_des'' = x''' of the command
    dt = float(tr.t[1] - tr.t[0])
    cmd_jerk[1:-2] = np.sum((np.diff(tr.v_des[:-1], n=2, axis=0) / dt**2) ** 2, axis=1)
    return {"status": r.status, "effort_dynamic": float(np.sum(dyn) * dt), "jerk_ee": float(np.sum(jerk) * dt),
            "cmd_jerk": float(np.sum(cmd_jerk) * dt),
            "dyn_share": {w: float(np.sum(dyn[m]) / np.sum(dyn)) for w, m in masks.items()},
            "jerk_share": {w: float(np.sum(jerk[m]) / np.sum(jerk)) for w, m in masks.items()},
            "peak_jerk_t": float(tr.t[int(np.argmax(jerk))]),
            "entry_t": float(tr.t[int(np.argmax(tr.mode == 1))]) if np.any(tr.mode == 1) else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--planner", default="boundary-following")
    ap.add_argument("--actuation", default="torque")
    ap.add_argument("--controller", default="dls")
    ap.add_argument("--window", type=float, default=0.05, help="half width of each window [s]")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    jobs = [(s, args.planner, args.actuation, args.controller, args.window) for s in range(args.trials)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    print(f"{args.planner}, {args.actuation} actuation, {args.controller}, seed 0-{args.trials - 1}, "
          f"windows ±{args.window} s, {args.workers} workers")
    print(f"reached {sum(r['status'] == 'reached' for r in rows)}/{len(rows)}; median effort_dynamic "
          f"{statistics.median(r['effort_dynamic'] for r in rows):.4g} N²m²s, median jerk_ee "
          f"{statistics.median(r['jerk_ee'] for r in rows):.4g} m²/s⁵ (commanded path alone: "
          f"{statistics.median(r['cmd_jerk'] for r in rows):.4g})")
    print("| window | share of effort_dynamic (median) | share of jerk_ee (median) |\n|---|---|---|")
    for w in WINDOWS:
        print(f"| {w} | {statistics.median(r['dyn_share'][w] for r in rows):.1%} | "
              f"{statistics.median(r['jerk_share'][w] for r in rows):.1%} |")


if __name__ == "__main__":
    main()
