"""Plots of a trial, of a bench folder and of the three planners side by side (matplotlib, PNG and SVG).

matplotlib is imported by this module only (never at `import armbug`), and only its object API is
used (`matplotlib.figure.Figure`, rendered by the Agg/SVG canvases): no pyplot, no global backend
switch, so calling these functions leaves a user's interactive matplotlib alone.

    plot_run("runs/seed0", "plots/")        # path3d, clearance, modes, joint_speeds (.png + .svg)
    plot_bench("bench-out", "plots/")       # success_rates, path_ratio, clearance
    plot_planner_clearances(armbug.seed_scenario(0), "plots/", sim="kinematic")
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..core import iiwa
from ..core.errors import InputError
from ..core.geometry import quat_xyzw_to_matrix
from ..core.metrics import shortest_path_m
from ..core.obstacles import BoxObstacle
from ..core.scenario import Scenario, make_scenario
from ..experiments.report import wilson_interval
from ..planners import PLANNERS, Mode
from ..trial import run_trial
from . import records
from .records import BenchData, BenchLike, TrialLike, TrialRecord, as_record, load_bench, switch_indices
from .shortest_path import shortest_path_polyline

FORMATS = ("png", "svg")
DPI = 110
"""PNG resolution [dots per inch]; figure sizes below are in inches."""
TRIAL_FIGSIZE_IN = (7.0, 4.0)
PATH3D_FIGSIZE_IN = (6.5, 6.0)
BENCH_FIGSIZE_IN = (8.0, 4.5)
PLANNER_COLORS = {"go-to-goal": "#7f7f7f", "potential-field": "#ff7f0e", "boundary-following": "#1f77b4"}
FALLBACK_COLORS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
MODE_COLORS = {int(Mode.GO_TO_GOAL): "#d62728", int(Mode.FOLLOW_BOUNDARY): "#1f77b4"}
"""The video's colours: red trail (going to the goal), blue tangents (following the boundary)."""
EE_COLOR = "#d62728"
ARM_COLOR = "#9467bd"
SWITCH_COLOR = "#2ca02c"
SHORTEST_COLOR = "black"
SPHERE_COLOR = "#e07070"
SPHERE_ALPHA = 0.35
SPHERE_MESH_POINTS = 25
"""Wireframe sphere resolution (meridians and parallels) ..."""
SPHERE_WIRE_STRIDE = 2
"""... and every how many of them a wire is drawn."""
FOLLOW_SHADE_ALPHA = 0.12
LIMIT_COLOR = "#d62728"
VIEW_ELEVATION_DEG = 12.0
VIEW_AZIMUTH_DEG = -155.0
"""The 3-D path's view: from -x (the video's side), turned a little and from slightly above."""
STATUS_MARKERS = {"reached": "o", "collision": "X", "deadlock": "s", "timeout": "D"}
JITTER_WIDTH = 0.12
"""Half-width of the horizontal jitter of individual trials on the box plots [box widths]."""
GROUP_WIDTH_IN = 1.3
"""Bench figures are at least this wide per group [in], so that the group labels fit."""
JITTER_SEED = 0
"""Seed of the (cosmetic) jitter's generator, so the plots are reproducible."""
PLANNER_ORDER = tuple(PLANNERS)
DEFAULT_CLEARANCE_SIM = "kinematic"
JOINT_SPEED_YMAX = 1.45
"""Top of the joint-speed plot's axis (room for the legend above the limit line at 1)."""


def planner_color(planner: str, index: int = 0) -> str:
    return PLANNER_COLORS.get(planner, FALLBACK_COLORS[index % len(FALLBACK_COLORS)])


def save_figure(fig: Figure, out_dir: str | Path, stem: str, formats: Sequence[str] = FORMATS) -> list[Path]:
    """`fig` as out_dir/stem.<format> for each format; the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        if fmt not in FORMATS:
            raise InputError("formats", f"unknown format {fmt!r}; use {list(FORMATS)}")
        path = out_dir / f"{stem}.{fmt}"
        metadata = {"Date": None} if fmt == "svg" else None
        fig.savefig(path, format=fmt, dpi=DPI, bbox_inches="tight", metadata=metadata)
        paths.append(path)
    return paths


def figure_png_bytes(fig: Figure) -> bytes:
    """The figure as PNG bytes (for embedding in the HTML report)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    return buf.getvalue()


# -- one trial ----------------------------------------------------------------------------------------
def _sphere_wire(ax: Any, center: np.ndarray, radius: float) -> None:
    u = np.linspace(0.0, 2.0 * math.pi, SPHERE_MESH_POINTS)
    v = np.linspace(0.0, math.pi, SPHERE_MESH_POINTS)
    xs = center[0] + radius * np.outer(np.cos(u), np.sin(v))
    ys = center[1] + radius * np.outer(np.sin(u), np.sin(v))
    zs = center[2] + radius * np.outer(np.ones_like(u), np.cos(v))
    ax.plot_wireframe(xs, ys, zs, rstride=SPHERE_WIRE_STRIDE, cstride=SPHERE_WIRE_STRIDE, color=SPHERE_COLOR,
                      alpha=SPHERE_ALPHA, linewidth=0.6)


def _box_edges(ax: Any, box: BoxObstacle) -> None:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    corners = box.center_world + (signs * box.half_extents_m) @ quat_xyzw_to_matrix(box.quat_xyzw).T   # (8, 3)
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(signs[i] != signs[j]) == 1:
                ax.plot(*corners[[i, j]].T, color="#8b0000", linewidth=1.0)


def _mode_segments(ax: Any, x: np.ndarray, mode: np.ndarray, record: TrialRecord) -> None:
    cuts = np.concatenate([[0], switch_indices(mode), [len(mode)]])
    labelled: set[int] = set()
    for a, b in zip(cuts[:-1], cuts[1:]):
        code = int(mode[a])
        seg = x[a: min(b + 1, len(x))]
        ax.plot(*seg.T, color=MODE_COLORS.get(code, "black"), linewidth=2.0,
                label=f"EE path: {record.mode_name(code)}" if code not in labelled else None)
        labelled.add(code)


def _equal_3d_limits(ax: Any, points: np.ndarray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.05
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def figure_path3d(trial: TrialLike) -> Figure:
    """3-D end-effector path coloured by mode, each obstacle's d_min sphere (wireframe), the
    analytic shortest path (one point or sphere obstacle) and the switch points."""
    record = as_record(trial)
    traj, scen = record.trajectory, record.scenario
    fig = Figure(figsize=PATH3D_FIGSIZE_IN)
    ax = fig.add_subplot(projection="3d")
    extent = [traj.x, scen.start[None], scen.target[None]]
    for obstacle in scen.obstacles:
        radius = obstacle.curvature_radius_m + scen.d_min
        _sphere_wire(ax, obstacle.center_world, radius)
        ax.scatter(*obstacle.center_world, color="#8b0000", s=20)
        if isinstance(obstacle, BoxObstacle):
            _box_edges(ax, obstacle)
        extent.append(obstacle.center_world + radius * np.vstack([np.eye(3), -np.eye(3)]))
    _mode_segments(ax, traj.x, traj.mode, record)
    if shortest_path_m(scen) is not None:
        obstacle = scen.obstacles[0]
        poly = shortest_path_polyline(scen.start, scen.target, obstacle.center_world,
                                      obstacle.curvature_radius_m + scen.d_min)
        ax.plot(*poly.T, color=SHORTEST_COLOR, linestyle="--", linewidth=1.2, label="analytic shortest path")
    sw = switch_indices(traj.mode)
    if len(sw):
        ax.scatter(*traj.x[sw].T, color=SWITCH_COLOR, s=60, marker="P", depthshade=False, label="switch points")
    ax.scatter(*scen.start, color="black", marker="o", s=30, label="start")
    ax.scatter(*scen.target, color="black", marker="*", s=90, label="target")
    _equal_3d_limits(ax, np.vstack(extent))
    ax.view_init(elev=VIEW_ELEVATION_DEG, azim=VIEW_AZIMUTH_DEG)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{record.label}\nd_min = {scen.d_min:g} m")
    ax.legend(loc="upper left", fontsize="small")
    return fig


def _shade_following(ax: Any, t: np.ndarray, mode: np.ndarray) -> None:
    following = mode == int(Mode.FOLLOW_BOUNDARY)
    if not following.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], following.astype(int), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color=MODE_COLORS[int(Mode.FOLLOW_BOUNDARY)],
                   alpha=FOLLOW_SHADE_ALPHA, linewidth=0, label="FOLLOW_BOUNDARY" if k == 0 else None)


def figure_clearance(trial: TrialLike) -> Figure:
    """End-effector and whole-arm clearance [m] against time [s], with the d_min line."""
    record = as_record(trial)
    traj = record.trajectory
    fig = Figure(figsize=TRIAL_FIGSIZE_IN)
    ax = fig.add_subplot()
    _shade_following(ax, traj.t, traj.mode)
    ax.plot(traj.t, traj.d_ee, color=EE_COLOR, label="end effector")
    if record.has_arm and np.isfinite(traj.d_arm).any():
        ax.plot(traj.t, traj.d_arm, color=ARM_COLOR, label="whole arm (closest link)")
    ax.axhline(record.scenario.d_min, color="black", linestyle="--", linewidth=1.0,
               label=f"d_min = {record.scenario.d_min:g} m")
    for i in switch_indices(traj.mode):
        ax.axvline(traj.t[i], color=SWITCH_COLOR, linestyle=":", linewidth=1.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("clearance from obstacle surface [m]")
    ax.set_title(record.label)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def figure_modes(trial: TrialLike) -> Figure:
    """Mode timeline: one bar per mode, filled where the planner was in it; switch times marked."""
    record = as_record(trial)
    traj = record.trajectory
    fig = Figure(figsize=(TRIAL_FIGSIZE_IN[0], TRIAL_FIGSIZE_IN[1] * 0.5))
    ax = fig.add_subplot()
    codes = sorted(record.mode_names)
    dt = float(np.median(np.diff(traj.t))) if len(traj) > 1 else 0.0
    cuts = np.concatenate([[0], switch_indices(traj.mode), [len(traj)]])
    for a, b in zip(cuts[:-1], cuts[1:]):
        code = int(traj.mode[a])
        end_t = traj.t[b] if b < len(traj) else traj.t[-1] + dt
        row = codes.index(code) if code in codes else len(codes)
        ax.broken_barh([(traj.t[a], end_t - traj.t[a])], (row - 0.35, 0.7), color=MODE_COLORS.get(code, "gray"))
    for i in switch_indices(traj.mode):
        ax.axvline(traj.t[i], color=SWITCH_COLOR, linestyle=":", linewidth=1.0)
    ax.set_yticks(range(len(codes)), [record.mode_names[c] for c in codes])
    ax.set_ylim(-0.6, len(codes) - 0.4)
    ax.set_xlim(traj.t[0], traj.t[-1] + dt)
    ax.set_xlabel("time [s]")
    ax.set_title(f"{record.label}: {len(switch_indices(traj.mode))} mode switches")
    ax.grid(axis="x", alpha=0.3)
    return fig


def figure_joint_speeds(trial: TrialLike) -> Figure:
    """|qd_i| / limit_i against time for the 7 joints, with the limit line at 1 (datasheet limits,
    armbug.robot.JOINT_SPEED_LIMIT_RAD_S). InputError for the point sim (no joints)."""
    record = as_record(trial)
    if not record.has_arm:
        raise InputError("trial", "the point sim has no joints: no joint-speed plot")
    traj = record.trajectory
    ratio = np.abs(traj.qd) / iiwa.JOINT_SPEED_LIMIT_RAD_S         # (T, 7)
    fig = Figure(figsize=TRIAL_FIGSIZE_IN)
    ax = fig.add_subplot()
    for j in range(ratio.shape[1]):
        ax.plot(traj.t, ratio[:, j], linewidth=1.2,
                label=f"joint {j + 1} ({iiwa.JOINT_SPEED_LIMIT_DEG_S[j]:g} deg/s)")
    ax.axhline(1.0, color=LIMIT_COLOR, linestyle="--", linewidth=1.2, label="limit")
    ax.set_ylim(0.0, max(JOINT_SPEED_YMAX, float(np.max(ratio)) * 1.05))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|joint speed| / datasheet limit")
    ax.set_title(f"{record.label}: peak {float(np.max(ratio)):.3f}")
    ax.legend(fontsize="x-small", ncol=4, loc="upper center")
    ax.grid(alpha=0.3)
    return fig


TRIAL_FIGURES = {"path3d": figure_path3d, "clearance": figure_clearance, "modes": figure_modes,
                 "joint_speeds": figure_joint_speeds}
"""Every trial plot by file stem; `joint_speeds` only with an arm."""


def trial_figures(trial: TrialLike) -> dict[str, Figure]:
    """Every applicable trial figure by name."""
    record = as_record(trial)
    return {name: make(record) for name, make in TRIAL_FIGURES.items()
            if name != "joint_speeds" or record.has_arm}


def plot_run(trial: TrialLike, out_dir: str | Path, formats: Sequence[str] = FORMATS,
             prefix: str = "") -> list[Path]:
    """Every trial plot of a TrialResult, TrialRecord or `armbug run --out` folder into out_dir as
    <prefix><name>.<format>: path3d, clearance, modes, joint_speeds (not for the point sim)."""
    paths: list[Path] = []
    for name, fig in trial_figures(trial).items():
        paths += save_figure(fig, out_dir, prefix + name, formats)
    return paths


# -- a bench folder -----------------------------------------------------------------------------------
def _suite_d_min(suite: str) -> float | None:
    try:
        return make_scenario(suite, 0).d_min
    except (InputError, RuntimeError):
        return None


def _ordered_groups(data: BenchData) -> list[tuple[Any, ...]]:
    """Group keys, planners in PLANNER_ORDER, then first-seen order."""
    keys = list(data.groups())
    rank = {p: k for k, p in enumerate(PLANNER_ORDER)}
    return sorted(keys, key=lambda key: (rank.get(key[0], len(rank)), keys.index(key)))


def _suites(data: BenchData) -> list[str]:
    return list(dict.fromkeys(str(r["suite"]) for r in data.rows))


def success_table(data: BenchData) -> list[dict[str, Any]]:
    """Per group: label, planner, suite, reached, trials, rate and its Wilson 95 % interval."""
    out = []
    groups = data.groups()
    for key in _ordered_groups(data):
        rows = groups[key]
        k = sum(r["status"] == "reached" for r in rows)
        low, high = wilson_interval(k, len(rows))
        out.append({"key": key, "label": data.group_label(key, sep=" / "), "planner": key[0], "suite": key[3],
                    "reached": k, "trials": len(rows), "rate": k / len(rows), "ci_low": low, "ci_high": high})
    return out


def _title(data: BenchData, what: str) -> str:
    meta = data.meta
    bits = [f"{key} {meta[key]}" for key in ("sim", "controller") if meta.get(key)]
    if meta.get("noise"):
        bits.append(f"noise {meta['noise']} m")
    if data.is_store and data.source is not None:
        bits.append(data.source.name)
    return what + (f" ({', '.join(bits)})" if bits else "")


SUITE_HATCHES = ("", "//", "..", "xx", "\\\\", "--")


def _planner_index(planner: str) -> int:
    return PLANNER_ORDER.index(planner) if planner in PLANNER_ORDER else len(PLANNER_ORDER)


def figure_success_rates(bench: BenchLike) -> Figure:
    """Reached / trials per group (planner, suite, and whatever else varies), with Wilson 95 %
    confidence intervals; colour by planner, hatch by suite."""
    data = load_bench(bench)
    table = success_table(data)
    suites = _suites(data)
    fig = Figure(figsize=(_bench_width(data), BENCH_FIGSIZE_IN[1]))
    ax = fig.add_subplot()
    for x, entry in enumerate(table):
        err = [[max(0.0, entry["rate"] - entry["ci_low"])], [max(0.0, entry["ci_high"] - entry["rate"])]]
        ax.bar(x, entry["rate"], 0.7, color=planner_color(entry["planner"], _planner_index(entry["planner"])),
               hatch=SUITE_HATCHES[suites.index(str(entry["suite"])) % len(SUITE_HATCHES)], edgecolor="black",
               linewidth=0.6, yerr=err, capsize=4, error_kw={"linewidth": 1.0})
        ax.text(x, entry["ci_high"] + 0.02, f"{entry['reached']}/{entry['trials']}", ha="center", va="bottom",
                fontsize="small")
    ax.set_xticks(range(len(table)), [data.group_label(e["key"]) for e in table], fontsize="x-small")
    ax.set_ylim(0.0, 1.15)
    ax.set_ylabel("reached (95 % Wilson interval)")
    handles = [Patch(facecolor="white", edgecolor="black", hatch=SUITE_HATCHES[k % len(SUITE_HATCHES)],
                     label=f"suite {suite}") for k, suite in enumerate(suites)]
    ax.legend(handles=handles, fontsize="small", loc="upper left")
    ax.set_title(_title(data, "Success rate per group"))
    ax.grid(axis="y", alpha=0.3)
    return fig


def _box_groups(ax: Any, data: BenchData, column: str, reached_only: bool,
                reference: dict[str, float | None] | None = None) -> None:
    """Box plot + jittered points of `column` per group, with an optional per-suite reference."""
    rng = np.random.default_rng(JITTER_SEED)
    groups = data.groups()
    labels: list[str] = []
    for pos, key in enumerate(_ordered_groups(data)):
        rows = groups[key]
        planner, suite = str(key[0]), str(key[3])
        values = [float(r[column]) for r in rows if r.get(column) is not None
                  and (not reached_only or r["status"] == "reached") and math.isfinite(float(r[column]))]
        color = planner_color(planner, _planner_index(planner))
        if values:
            box = ax.boxplot([values], positions=[pos], widths=0.5, patch_artist=True, showfliers=False,
                             medianprops={"color": "black"})
            for patch in box["boxes"]:
                patch.set_facecolor(color)
                patch.set_alpha(0.45)
            jitter = rng.uniform(-JITTER_WIDTH, JITTER_WIDTH, len(values))
            ax.scatter(pos + jitter, values, s=10, color=color, edgecolor="black", linewidth=0.3, zorder=3)
        else:
            ax.text(pos, 0.5, "none", transform=ax.get_xaxis_transform(), ha="center", fontsize="small",
                    color="gray")
        if reference and reference.get(suite) is not None:
            ax.hlines(reference[suite], pos - 0.35, pos + 0.35, color="black", linestyle="--", linewidth=1.0)
        labels.append(f"{data.group_label(key)}\n(n={len(values)})")
    ax.set_xticks(range(len(labels)), labels, fontsize="x-small")
    ax.set_xlim(-0.6, max(len(labels), 1) - 0.4)


def _bench_width(data: BenchData) -> float:
    """Figure width [in]: BENCH_FIGSIZE_IN's, or wider for many groups."""
    return max(BENCH_FIGSIZE_IN[0], GROUP_WIDTH_IN * len(data.groups()))


def figure_path_ratios(bench: BenchLike) -> Figure:
    """Path length / analytic shortest path of the reached trials, per group."""
    data = load_bench(bench)
    fig = Figure(figsize=(_bench_width(data), BENCH_FIGSIZE_IN[1]))
    ax = fig.add_subplot()
    _box_groups(ax, data, "path_ratio", reached_only=True)
    ax.axhline(1.0, color="black", linestyle=":", linewidth=1.0, label="shortest path")
    ax.set_ylabel("path ratio (reached trials)")
    ax.set_title(_title(data, "Path length / analytic shortest path"))
    ax.legend(fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    return fig


def figure_bench_clearances(bench: BenchLike) -> Figure:
    """Minimum end-effector and whole-arm clearance of every trial, per group; the dashed segment
    over each group is its suite's d_min."""
    data = load_bench(bench)
    d_min = {suite: _suite_d_min(suite) for suite in _suites(data)}
    has_arm = any(r.get("min_clearance_arm") is not None for r in data.rows)
    fig = Figure(figsize=(_bench_width(data), BENCH_FIGSIZE_IN[1] * (2 if has_arm else 1)))
    axes = fig.subplots(2 if has_arm else 1, 1, squeeze=False)[:, 0]
    _box_groups(axes[0], data, "min_clearance_ee", reached_only=False, reference=d_min)
    axes[0].set_ylabel("min EE clearance [m]")
    axes[0].set_title(_title(data, "Minimum clearance per trial (dashed: d_min)"))
    if has_arm:
        _box_groups(axes[1], data, "min_clearance_arm", reached_only=False)
        axes[1].set_ylabel("min whole-arm clearance [m]")
    for ax in axes:
        ax.set_ylim(bottom=0.0)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


BENCH_FIGURES = {"success_rates": figure_success_rates, "path_ratio": figure_path_ratios,
                 "clearance": figure_bench_clearances}


def bench_figures(bench: BenchLike) -> dict[str, Figure]:
    data = load_bench(bench)
    return {name: make(data) for name, make in BENCH_FIGURES.items()}


def plot_bench(bench: BenchLike, out_dir: str | Path, formats: Sequence[str] = FORMATS,
               prefix: str = "") -> list[Path]:
    """Every bench plot of an `armbug bench --out` folder, a sweep store or their rows into out_dir
    as <prefix><name>.<format>: success_rates, path_ratio, clearance."""
    paths: list[Path] = []
    for name, fig in bench_figures(bench).items():
        paths += save_figure(fig, out_dir, prefix + name, formats)
    return paths


# -- the three planners ---------------------------------------------------------------------------------
def run_planners(scenario: Scenario, sim: str = DEFAULT_CLEARANCE_SIM,
                 planners: Sequence[str] = PLANNER_ORDER, **trial_kwargs: Any) -> dict[str, TrialRecord]:
    """One trial per planner on `scenario` (same seed), by planner name."""
    return {p: TrialRecord.from_result(run_trial(scenario, planner=p, sim=sim, **trial_kwargs)) for p in planners}


def figure_planner_clearances(records: dict[str, TrialLike]) -> Figure:
    """End-effector (and whole-arm) clearance against time for several planners on one scenario;
    each curve ends with a marker for its ending (o reached, X collision, s deadlock, D timeout)."""
    recs = {name: as_record(r) for name, r in records.items()}
    if not recs:
        raise InputError("records", "no trials to plot")
    first = next(iter(recs.values()))
    has_arm = all(r.has_arm for r in recs.values())
    fig = Figure(figsize=(TRIAL_FIGSIZE_IN[0], TRIAL_FIGSIZE_IN[1] * (1.8 if has_arm else 1)))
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


def plot_planner_clearances(scenario: Scenario, out_dir: str | Path, sim: str = DEFAULT_CLEARANCE_SIM,
                            planners: Sequence[str] = PLANNER_ORDER, formats: Sequence[str] = FORMATS,
                            records: dict[str, TrialLike] | None = None, stem: str = "planner_clearances",
                            **trial_kwargs: Any) -> list[Path]:
    """Run each planner on `scenario` (unless `records` are given) and plot their clearances
    against time into out_dir/<stem>.<format>."""
    recs = records if records is not None else run_planners(scenario, sim, planners, **trial_kwargs)
    return save_figure(figure_planner_clearances(recs), out_dir, stem, formats)


# -- either -----------------------------------------------------------------------------------------
def plot_path(path: str | Path, out_dir: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """`armbug plot PATH`: the trial plots of a run folder, or the bench plots of a bench folder or
    a sweep's results store."""
    if records.is_run_dir(path):
        return plot_run(path, out_dir, formats)
    if records.is_bench_dir(path) or records.is_store_file(path) or Path(path).suffix == ".csv":
        return plot_bench(path, out_dir, formats)
    raise InputError("path", f"{path} is neither an `armbug run --out` folder (scenario.json, trajectory.npz, "
                             "result.json), an `armbug bench --out` folder (results.csv) nor a results store")
