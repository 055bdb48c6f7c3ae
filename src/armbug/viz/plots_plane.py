"""Top-down pictures of 2-D trials: obstacles, their d_min-inflated boundary (the union's),
the reference point's path coloured by mode, the switch points, the yardstick's length and,
for a wheeled robot, its footprint every few seconds.

    plot_plane_run("runs/husky", "plots/")          # plane.png / plane.svg
    figure_plane_paths([rec_bf, rec_bug2, ...])     # several planners on one scenario
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from ..core import husky
from ..core.obstacles import BoxObstacle, SphereObstacle
from ..core.planar import footprint_box
from ..core.scenario import Scenario
from ..planners import Mode
from .figures import FORMATS, MODE_COLORS, SWITCH_COLOR, planner_color, save_figure
from .records import TrialLike, TrialRecord, as_record, switch_indices

PLANE_FIGSIZE_IN = (7.5, 4.5)
"""Width and height of a top-down figure [in]."""
OBSTACLE_COLOR = "#8b0000"
INFLATED_COLOR = "#e07070"
FOOTPRINT_COLOR = "#555555"
FOOTPRINT_EVERY_S = 2.0
"""A wheeled robot's footprint is drawn every this many seconds [s]."""
GRID_POINTS = 400
"""Samples per axis of the distance field whose d_min level set is the inflated boundary."""
MARGIN_M = 1.5
"""The view extends this far [m] beyond start, target and obstacles."""
POINT_DRAW_RADIUS_M = 0.05


def _extent(scenario: Scenario, paths: Sequence[np.ndarray]) -> tuple[float, float, float, float]:
    pts = [scenario.start, scenario.target, *(o.center_world for o in scenario.obstacles), *paths]
    stacked = np.vstack([np.atleast_2d(p) for p in pts])
    reach = max(o.bounding_radius_m for o in scenario.obstacles) + scenario.d_min
    lo, hi = stacked.min(axis=0) - MARGIN_M, stacked.max(axis=0) + MARGIN_M
    lo = np.minimum(lo, np.min([o.center_world for o in scenario.obstacles], axis=0) - reach)
    hi = np.maximum(hi, np.max([o.center_world for o in scenario.obstacles], axis=0) + reach)
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def draw_scene(ax: Axes, scenario: Scenario, extent: tuple[float, float, float, float]) -> None:
    """Obstacles (filled), the d_min level set of the distance to their union (dashed), start, target."""
    for obstacle in scenario.obstacles:
        if isinstance(obstacle, BoxObstacle):
            ax.add_patch(Polygon(obstacle.corners_world(), closed=True, color=OBSTACLE_COLOR, alpha=0.8))
        else:
            radius = obstacle.radius_m if isinstance(obstacle, SphereObstacle) else POINT_DRAW_RADIUS_M
            ax.add_patch(Circle(tuple(obstacle.center_world), radius, color=OBSTACLE_COLOR, alpha=0.8))
    xs = np.linspace(extent[0], extent[1], GRID_POINTS)
    ys = np.linspace(extent[2], extent[3], GRID_POINTS)
    gx, gy = np.meshgrid(xs, ys)
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    field = np.min([[o.surface_distance_m(p) for p in grid] for o in scenario.obstacles], axis=0)
    ax.contour(gx, gy, field.reshape(gx.shape), levels=[scenario.d_min], colors=INFLATED_COLOR,
               linestyles="--", linewidths=1.0)
    ax.plot(*scenario.start, "ko", ms=6)
    ax.plot(*scenario.target, "k*", ms=11)
    ax.set_aspect("equal")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_footprints(ax: Axes, record: TrialRecord) -> None:
    traj = record.trajectory
    if traj.pose.shape[1] != 3 or len(traj) == 0:
        return
    every = max(1, int(round(FOOTPRINT_EVERY_S / max(float(np.median(np.diff(traj.t))), 1e-9))))
    for pose in (*traj.pose[::every], traj.pose[-1]):
        body = footprint_box(pose, husky.HALF_LENGTH_M, husky.HALF_WIDTH_M)
        ax.add_patch(Polygon(body.corners_world(), closed=True, fill=False, ec=FOOTPRINT_COLOR, lw=0.7))


def figure_plane_run(trial: TrialLike) -> Figure:
    """One 2-D trial from above: the path coloured by mode, the switches, the footprints."""
    record = as_record(trial)
    traj = record.trajectory
    fig = Figure(figsize=PLANE_FIGSIZE_IN)
    ax = fig.add_subplot()
    draw_scene(ax, record.scenario, _extent(record.scenario, [traj.x]))
    _draw_footprints(ax, record)
    for code in (int(Mode.GO_TO_GOAL), int(Mode.FOLLOW_BOUNDARY)):
        masked = np.where((traj.mode == code)[:, None], traj.x, np.nan)
        ax.plot(masked[:, 0], masked[:, 1], color=MODE_COLORS[code], lw=1.8, label=record.mode_name(code))
    switches = switch_indices(traj.mode)
    if len(switches):
        ax.plot(traj.x[switches, 0], traj.x[switches, 1], "o", color=SWITCH_COLOR, ms=6, label="switch")
    ratio = record.metrics.get("path_ratio")
    ratio_text = "n/a" if ratio is None else f"{ratio:.3f}"
    ax.set_title(f"{record.label}, path ratio {ratio_text}", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def figure_plane_paths(trials: Sequence[TrialLike], title: str = "") -> Figure:
    """Several trials of one 2-D scenario (e.g. one per planner) from above, one colour each."""
    records = [as_record(t) for t in trials]
    scenario = records[0].scenario
    fig = Figure(figsize=PLANE_FIGSIZE_IN)
    ax = fig.add_subplot()
    draw_scene(ax, scenario, _extent(scenario, [r.trajectory.x for r in records]))
    for k, record in enumerate(records):
        ax.plot(record.trajectory.x[:, 0], record.trajectory.x[:, 1], color=planner_color(record.planner, k),
                lw=1.6, label=f"{record.planner}: {record.status}")
        switches = switch_indices(record.trajectory.mode)
        if len(switches):
            ax.plot(record.trajectory.x[switches, 0], record.trajectory.x[switches, 1], "o", ms=4,
                    color=SWITCH_COLOR)
    ax.set_title(title or scenario.name, fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def plot_plane_run(trial: TrialLike, out_dir: str | Path, formats: Sequence[str] = FORMATS,
                   prefix: str = "") -> list[Path]:
    """The top-down figure of a 2-D trial into out_dir as <prefix>plane.<format>."""
    return save_figure(figure_plane_run(trial), out_dir, prefix + "plane", formats)


__all__ = ["draw_scene", "figure_plane_paths", "figure_plane_run", "plot_plane_run"]
