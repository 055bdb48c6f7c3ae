"""The plots of one trial: its 3-D end-effector path, its clearances, its mode timeline and its
joint speeds (matplotlib Figures; see `figures` for the shared style and saving).

    plot_run("runs/seed0", "plots/")        # path3d, clearance, modes, joint_speeds (.png + .svg)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..core.errors import InputError
from ..core.geometry import quat_xyzw_to_matrix
from ..core.metrics import shortest_path_m
from ..core.obstacles import BoxObstacle
from ..planners import Mode
from .figures import FORMATS, MODE_COLORS, SWITCH_COLOR, TRIAL_FIGSIZE_IN, save_figure
from .records import TrialLike, TrialRecord, as_record, switch_indices
from .shortest_path import shortest_path_polyline

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d.axes3d import Axes3D

PATH3D_FIGSIZE_IN = (6.5, 6.0)
"""Width and height of the 3-D path figure [in]."""
EE_COLOR = "#d62728"
ARM_COLOR = "#9467bd"
SHORTEST_COLOR = "black"
BOX_EDGE_COLOR = "#8b0000"
SPHERE_COLOR = "#e07070"
SPHERE_ALPHA = 0.35
SPHERE_MESH_POINTS = 25
"""Wireframe sphere resolution (meridians and parallels) ..."""
SPHERE_WIRE_STRIDE = 2
"""... and every how many of them a wire is drawn."""
EXTENT_MARGIN = 1.05
"""The 3-D axes span the drawn points' largest extent times this."""
FOLLOW_SHADE_ALPHA = 0.12
LIMIT_COLOR = "#d62728"
VIEW_ELEVATION_DEG = 12.0
VIEW_AZIMUTH_DEG = -155.0
"""The 3-D path's view: from -x (the video's side), turned a little and from slightly above."""
JOINT_SPEED_YMAX = 1.45
"""Top of the joint-speed plot's axis (room for the legend above the limit line at 1)."""


def _sphere_wire(ax: Axes3D, center: NDArray[np.float64], radius: float) -> None:
    """A wireframe sphere of `radius` [m] round `center` (3,) [m]."""
    u = np.linspace(0.0, 2.0 * math.pi, SPHERE_MESH_POINTS)
    v = np.linspace(0.0, math.pi, SPHERE_MESH_POINTS)
    xs = center[0] + radius * np.outer(np.cos(u), np.sin(v))
    ys = center[1] + radius * np.outer(np.sin(u), np.sin(v))
    zs = center[2] + radius * np.outer(np.ones_like(u), np.cos(v))
    ax.plot_wireframe(xs, ys, zs, rstride=SPHERE_WIRE_STRIDE, cstride=SPHERE_WIRE_STRIDE, color=SPHERE_COLOR,
                      alpha=SPHERE_ALPHA, linewidth=0.6)


def _box_edges(ax: Axes3D, box: BoxObstacle) -> None:
    """The 12 edges of a box obstacle."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    corners = box.center_world + (signs * box.half_extents_m) @ quat_xyzw_to_matrix(box.quat_xyzw).T   # (8, 3)
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(signs[i] != signs[j]) == 1:
                ax.plot(*corners[[i, j]].T, color=BOX_EDGE_COLOR, linewidth=1.0)


def _mode_segments(ax: Axes3D, x: NDArray[np.float64], mode: NDArray[np.int8], record: TrialRecord) -> None:
    """The path x (T, 3) [m] in one segment per stretch of constant mode, coloured by mode."""
    cuts = np.concatenate([[0], switch_indices(mode), [len(mode)]])
    labelled: set[int] = set()
    for a, b in zip(cuts[:-1], cuts[1:]):
        code = int(mode[a])
        seg = x[a: min(b + 1, len(x))]
        ax.plot(*seg.T, color=MODE_COLORS.get(code, "black"), linewidth=2.0,
                label=f"EE path: {record.mode_name(code)}" if code not in labelled else None)
        labelled.add(code)


def _equal_3d_limits(ax: Axes3D, points: NDArray[np.float64]) -> None:
    """Equal-aspect 3-D limits round `points` (N, 3) [m]."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * EXTENT_MARGIN
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _draw_obstacles(ax: Axes3D, record: TrialRecord) -> list[NDArray[np.float64]]:
    """Each obstacle's centre, its d_min sphere and (boxes) its edges; the points that must be in view [m]."""
    scen = record.scenario
    extent = []
    for obstacle in scen.obstacles:
        radius = obstacle.curvature_radius_m + scen.d_min
        _sphere_wire(ax, obstacle.center_world, radius)
        ax.scatter(*obstacle.center_world, color=BOX_EDGE_COLOR, s=20)
        if isinstance(obstacle, BoxObstacle):
            _box_edges(ax, obstacle)
        extent.append(obstacle.center_world + radius * np.vstack([np.eye(3), -np.eye(3)]))
    return extent


def figure_path3d(trial: TrialLike) -> Figure:
    """3-D end-effector path [m] coloured by mode, each obstacle's d_min sphere (wireframe), the
    analytic shortest path (one point or sphere obstacle) and the switch points."""
    record = as_record(trial)
    traj, scen = record.trajectory, record.scenario
    fig = Figure(figsize=PATH3D_FIGSIZE_IN)
    ax: Axes3D = fig.add_subplot(projection="3d")
    extent = [traj.x, scen.start[None], scen.target[None], *_draw_obstacles(ax, record)]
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


def _shade_following(ax: Axes, t: NDArray[np.float64], mode: NDArray[np.int8]) -> None:
    """Shade the time spans [s] spent in FOLLOW_BOUNDARY."""
    following = mode == int(Mode.FOLLOW_BOUNDARY)
    if not following.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], following.astype(int), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(float(t[a]), float(t[min(b, len(t) - 1)]), color=MODE_COLORS[int(Mode.FOLLOW_BOUNDARY)],
                   alpha=FOLLOW_SHADE_ALPHA, linewidth=0, label="FOLLOW_BOUNDARY" if k == 0 else None)


def _mark_switches(ax: Axes, record: TrialRecord) -> None:
    """A dotted vertical line at each mode switch time [s]."""
    traj = record.trajectory
    for i in switch_indices(traj.mode):
        ax.axvline(float(traj.t[i]), color=SWITCH_COLOR, linestyle=":", linewidth=1.0)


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
    _mark_switches(ax, record)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("clearance from obstacle surface [m]")
    ax.set_title(record.label)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def figure_modes(trial: TrialLike) -> Figure:
    """Mode timeline against time [s]: one bar per mode, filled where the planner was in it;
    switch times marked."""
    record = as_record(trial)
    traj = record.trajectory
    fig = Figure(figsize=(TRIAL_FIGSIZE_IN[0], TRIAL_FIGSIZE_IN[1] * 0.5))
    ax = fig.add_subplot()
    codes = sorted(record.mode_names)
    dt = float(np.median(np.diff(traj.t))) if len(traj) > 1 else 0.0      # [s]
    cuts = np.concatenate([[0], switch_indices(traj.mode), [len(traj)]])
    for a, b in zip(cuts[:-1], cuts[1:]):
        code = int(traj.mode[a])
        start_t = float(traj.t[a])
        end_t = float(traj.t[b]) if b < len(traj) else float(traj.t[-1]) + dt
        row = codes.index(code) if code in codes else len(codes)
        ax.broken_barh([(start_t, end_t - start_t)], (row - 0.35, 0.7), color=MODE_COLORS.get(code, "gray"))
    _mark_switches(ax, record)
    ax.set_yticks(range(len(codes)), [record.mode_names[c] for c in codes])
    ax.set_ylim(-0.6, len(codes) - 0.4)
    ax.set_xlim(float(traj.t[0]), float(traj.t[-1]) + dt)
    ax.set_xlabel("time [s]")
    ax.set_title(f"{record.label}: {len(switch_indices(traj.mode))} mode switches")
    ax.grid(axis="x", alpha=0.3)
    return fig


def figure_joint_speeds(trial: TrialLike) -> Figure:
    """|qd_i| / limit_i against time [s] for the arm's joints, with the limit line at 1 (its data
    file's datasheet limits: `TrialRecord.arm_spec`). InputError for the point sim (no joints)."""
    record = as_record(trial)
    if not record.has_arm:
        raise InputError("trial", "the point sim has no joints: no joint-speed plot")
    traj = record.trajectory
    limit_rad_s = record.arm_spec.joint_speed_limit_rad_s
    ratio = np.abs(traj.qd) / limit_rad_s                            # (T, n)
    fig = Figure(figsize=TRIAL_FIGSIZE_IN)
    ax = fig.add_subplot()
    for j in range(ratio.shape[1]):
        ax.plot(traj.t, ratio[:, j], linewidth=1.2,
                label=f"joint {j + 1} ({math.degrees(float(limit_rad_s[j])):.4g} deg/s)")
    ax.axhline(1.0, color=LIMIT_COLOR, linestyle="--", linewidth=1.2, label="limit")
    ax.set_ylim(0.0, max(JOINT_SPEED_YMAX, float(np.max(ratio)) * 1.05))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|joint speed| / datasheet limit")
    ax.set_title(f"{record.label}: peak {float(np.max(ratio)):.3f}")
    ax.legend(fontsize="x-small", ncol=4, loc="upper center")
    ax.grid(alpha=0.3)
    return fig


TRIAL_FIGURES: dict[str, Callable[[TrialLike], Figure]] = {
    "path3d": figure_path3d, "clearance": figure_clearance, "modes": figure_modes,
    "joint_speeds": figure_joint_speeds}
"""Every trial plot by file stem; `joint_speeds` only with an arm."""


def trial_figures(trial: TrialLike) -> dict[str, Figure]:
    """Every applicable trial figure by name."""
    record = as_record(trial)
    return {name: make(record) for name, make in TRIAL_FIGURES.items()
            if name != "joint_speeds" or record.has_arm}


def plot_run(trial: TrialLike, out_dir: str | Path, formats: Sequence[str] = FORMATS,
             prefix: str = "") -> list[Path]:
    """Every trial plot of a trial result, TrialRecord or `armbug run --out` folder into out_dir as
    <prefix><name>.<format>: path3d, clearance, modes, joint_speeds (not for the point sim)."""
    paths: list[Path] = []
    for name, fig in trial_figures(trial).items():
        paths += save_figure(fig, out_dir, prefix + name, formats)
    return paths
