"""Several planners on one scenario, side by side: their clearances against time. The trials are
run by the caller (viz never runs a trial) and handed in as records.

    results = {p: armbug.run_trial(scenario, planner=p, sim="kinematic") for p in planners}
    plot_planner_clearances(results, "plots/")
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from matplotlib.figure import Figure

from ..core.errors import InputError
from .figures import FORMATS, TRIAL_FIGSIZE_IN, planner_color, save_figure
from .records import TrialLike, as_record

STATUS_MARKERS = {"reached": "o", "collision": "X", "deadlock": "s", "timeout": "D"}
"""The marker that ends each planner's curve, by the trial's ending."""
ARM_HEIGHT_FACTOR = 1.8
"""The figure is this much taller when it has a second (whole-arm) panel."""


def figure_planner_clearances(records: Mapping[str, TrialLike]) -> Figure:
    """End-effector (and whole-arm) clearance [m] against time [s] for several planners on one
    scenario, by planner name; each curve ends with a marker for its ending (o reached, X collision,
    s deadlock, D timeout). InputError when `records` is empty."""
    recs = {name: as_record(r) for name, r in records.items()}
    if not recs:
        raise InputError("records", "no trials to plot")
    first = next(iter(recs.values()))
    has_arm = all(r.has_arm for r in recs.values())
    fig = Figure(figsize=(TRIAL_FIGSIZE_IN[0], TRIAL_FIGSIZE_IN[1] * (ARM_HEIGHT_FACTOR if has_arm else 1)))
    axes = fig.subplots(2 if has_arm else 1, 1, sharex=True, squeeze=False)[:, 0]
    columns = [("d_ee", "end-effector clearance [m]")] + ([("d_arm", "whole-arm clearance [m]")] if has_arm else [])
    for ax, (column, ylabel) in zip(axes, columns):
        for k, (name, rec) in enumerate(recs.items()):
            values = getattr(rec.trajectory, column)
            color = planner_color(name, k)
            ax.plot(rec.trajectory.t, values, color=color, linewidth=1.6, label=f"{name}: {rec.status}")
            ax.scatter([rec.trajectory.t[-1]], [values[-1]], color=color, edgecolor="black", zorder=3,
                       marker=STATUS_MARKERS.get(rec.status, "o"), s=50)
        if column == "d_ee":
            ax.axhline(first.scenario.d_min, color="black", linestyle="--", linewidth=1.0,
                       label=f"d_min = {first.scenario.d_min:g} m")
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize="small")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{first.scenario.name} [{first.sim}]: the planners' clearances")
    fig.tight_layout()
    return fig


def plot_planner_clearances(records: Mapping[str, TrialLike], out_dir: str | Path,
                            formats: Sequence[str] = FORMATS, stem: str = "planner_clearances") -> list[Path]:
    """The planners' clearances (`figure_planner_clearances` of `records`, by planner name) into
    out_dir/<stem>.<format>; the paths written."""
    return save_figure(figure_planner_clearances(records), out_dir, stem, formats)
