"""The effort table: velocity vs torque actuation x dls/qp x boundary-following(-smooth).

    python benchmarks/effort_table.py [--trials 50] [--wide 10] [--workers 2] [--plot FILE.png]

The write-up's experiment (seed suite seeds 0..trials-1 plus wide seeds 0..wide-1), dynamic
sim, for every combination. Prints a Markdown table: reached, minimum EE and arm clearance [m],
median path ratio and time [s], the median of every effort metric (core.metrics.effort_metrics),
the peak torque ratio, the worst tracking error [m], saturated steps, and the control-step
cost: the median wall time of one whole trial-loop step [us] (measure and record, planner,
controller, actuator, physics: the time between successive steps) and, within it, of the
actuator (computed torque: Pinocchio M and C q̇ + g, the law, the clip). Timings are noisy on
a shared machine; the effort numbers are deterministic.
With --plot: tau(t) and |x'''|(t) of seed 0 (torque actuation, dls) for both planners.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

import armbug.trial
from armbug import actuation as actuation_module
from armbug.core.scenario import make_scenario

PLANNERS = ("boundary-following", "boundary-following-smooth")
COMBOS = [(a, c, p) for a in ("velocity", "torque") for c in ("dls", "qp") for p in PLANNERS]
EFFORTS = ("effort_torque", "effort_dynamic", "energy", "effort_accel", "jerk_ee")


class _StepClock:
    """A trial observer noting the wall time [ns] of every control step (on_step)."""

    def __init__(self) -> None:
        self.stamps: list[int] = []

    def on_start(self, sim: Any, scenario: Any) -> None:
        pass

    def on_step(self, time_s: float, x_world: Any, out: Any) -> None:
        self.stamps.append(time.perf_counter_ns())


class _TimedActuator:
    """Wraps the trial's actuator and times its `command` [ns]."""

    def __init__(self, inner: Any, sink: list[int]) -> None:
        self.inner, self.sink = inner, sink

    def command(self, *args: Any) -> Any:
        t0 = time.perf_counter_ns()
        out = self.inner.command(*args)
        self.sink.append(time.perf_counter_ns() - t0)
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def one(job: tuple[str, str, str, str, int]) -> dict[str, Any]:
    actuation, controller, planner, suite, seed = job
    sink: list[int] = []
    make = actuation_module.make_actuator
    namespace = vars(armbug.trial)                     # the trial loop's own reference to it
    namespace["make_actuator"] = lambda *a: _TimedActuator(make(*a), sink)
    clock = _StepClock()
    try:
        r = armbug.trial.run_trial(make_scenario(suite, seed), planner=planner, controller=controller,
                                   actuation=actuation, observers=[clock])
    finally:
        namespace["make_actuator"] = make
    return {"combo": (actuation, controller, planner), "suite": suite, "status": r.status, **r.metrics,
            "step_us": float(np.median(np.diff(clock.stamps))) / 1e3, "actuator_us": float(np.median(sink)) / 1e3}


def _median(rows: list[dict[str, Any]], key: str) -> float:
    values = [r[key] for r in rows if r.get(key) is not None]
    return float(statistics.median(values)) if values else float("nan")


def table(rows: list[dict[str, Any]]) -> str:
    head = ("actuation", "controller", "planner", "reached", "min EE clr [m]", "min arm clr [m]", "median path ratio",
            "median time [s]", "effort_torque [N²m²s]", "effort_dynamic [N²m²s]", "energy [J]",
            "effort_accel [rad²/s³]", "jerk_ee [m²/s⁵]", "peak abs(τ)/limit", "max tracking err [m]",
            "saturated steps", "peak q̇/limit", "step [µs]", "actuator [µs]")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for combo in COMBOS:
        g = [r for r in rows if r["combo"] == combo]
        ok = [r for r in g if r["status"] == "reached"]
        track = [r["tracking_error"] for r in g if r["tracking_error"] is not None]
        sat = [r["saturated_steps"] for r in g if r["saturated_steps"] is not None]
        cells = [*combo, f"{len(ok)}/{len(g)}", f"{min(r['min_clearance_ee'] for r in g):.3f}",
                 f"{min(r['min_clearance_arm'] for r in g):.3f}", f"{_median(ok, 'path_ratio'):.3f}",
                 f"{_median(ok, 'time'):.2f}", *(f"{_median(g, k):.4g}" for k in EFFORTS),
                 f"{max(r['max_torque_ratio'] for r in g):.3f}", f"{max(track):.1e}" if track else "n/a",
                 str(sum(sat)) if sat else "n/a", f"{max(r['max_joint_speed_ratio'] for r in g):.3f}",
                 f"{_median(g, 'step_us'):.0f}", f"{_median(g, 'actuator_us'):.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bar(rows: list[dict[str, Any]]) -> str:
    """The issue's bar: seed suite, torque actuation, smooth against boundary-following."""
    lines = ["| controller | planner | reached | median effort_dynamic | median jerk_ee | median path ratio |",
             "|---|---|---|---|---|---|"]
    for controller in ("dls", "qp"):
        base: dict[str, float] = {}
        for planner in PLANNERS:
            g = [r for r in rows if r["combo"] == ("torque", controller, planner) and r["suite"] == "seed"]
            ok = [r for r in g if r["status"] == "reached"]
            med = {k: _median(g, k) for k in ("effort_dynamic", "jerk_ee")}
            base = base or med
            cut = {k: f" ({med[k] / base[k] - 1:+.1%})" if planner != PLANNERS[0] else "" for k in med}
            lines.append(f"| {controller} | {planner} | {len(ok)}/{len(g)} | {med['effort_dynamic']:.4g}"
                         f"{cut['effort_dynamic']} | {med['jerk_ee']:.4g}{cut['jerk_ee']} | "
                         f"{_median(ok, 'path_ratio'):.3f} |")
    return "\n".join(lines)


def plot(path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from armbug.core import iiwa

    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for col, planner in enumerate(PLANNERS):
        tr = armbug.trial.run_trial(make_scenario("seed", 0), planner=planner, actuation="torque").trajectory
        dt = float(tr.t[1] - tr.t[0])
        for j in range(iiwa.NUM_JOINTS):
            axes[0, col].plot(tr.t[:-1], tr.tau[:-1, j], lw=1, label=f"joint {j + 1}")
        jerk = np.linalg.norm(np.diff(tr.x, n=3, axis=0), axis=1) / dt**3
        axes[1, col].semilogy(tr.t[1:-2], np.maximum(jerk, 1e-3), lw=1)
        axes[0, col].set_title(f"{planner} (seed 0, torque, dls)")
        axes[1, col].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("τ [N·m]")
    axes[1, 0].set_ylabel("‖x⃛‖ [m/s³]")
    axes[0, 1].legend(fontsize=7, ncol=2)
    for ax in axes[1]:
        ax.set_ylim(1e-3, 1e5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--wide", type=int, default=10)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--plot", metavar="FILE.png")
    args = ap.parse_args()
    scenarios = [("seed", s) for s in range(args.trials)] + [("wide", s) for s in range(args.wide)]
    jobs = [(*combo, suite, seed) for combo in COMBOS for suite, seed in scenarios]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs, chunksize=4))
    print(f"seed 0-{args.trials - 1} + wide 0-{args.wide - 1}, dynamic sim, {args.workers} workers "
          f"on {os.cpu_count()} cores\n")
    print(table(rows))
    print("\nSeed suite only, torque actuation:\n")
    print(bar(rows))
    if args.plot:
        plot(args.plot)


if __name__ == "__main__":
    main()
