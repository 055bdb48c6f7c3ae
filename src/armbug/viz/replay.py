"""An interactive 3-D replay of a trial for the browser: a plotly figure with animation frames
and a slider (plotly is imported only inside `replay_figure`).

The robot is drawn as its link frames joined by a polyline ("skeleton"): the base and the
world positions of links 0..6's URDF frames, read from a kinematic PyBullet arm posed at the
recorded q (`ReplayScene.link_frames_world`). Also the obstacles with their translucent d_min
spheres, start and target, the path faintly, the switch points, and the end effector's red
trail so far. The point sim has no skeleton.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..planners import Mode
from .records import TrialLike, TrialRecord, as_record, frame_sample_indices, obstacle_centers_at, switch_indices
from .scene import ReplayScene

REPLAY_FPS = 10.0
"""Animation frames per simulated second [1/s]."""
MAX_TRAIL_POINTS = 400
"""The trail drawn in each frame is subsampled to at most this many vertices."""
SPHERE_MESH_POINTS = 24
FRAME_DURATION_MS = 100
"""Playback: time per animation frame [ms] (REPLAY_FPS in real time)."""
SKELETON_COLOR = "#333333"
TRAIL_COLOR = "#e41a1c"
PATH_COLOR = "#bbbbbb"
SWITCH_COLOR = "#2ca02c"
SPHERE_COLOR = "#e07070"
SPHERE_OPACITY = 0.18
OBSTACLE_COLOR = "#8b0000"
FOLLOW_COLOR = "#1f77b4"
CAMERA_EYE_HORIZONTAL = 1.75
"""How far the camera eye is from the scene's centre horizontally [scene box units]."""
CAMERA_EYE_RISE = 0.6
"""How high the eye is above the scene's centre [scene box units]."""
SCENE_MARGIN_M = 0.05
FIGURE_HEIGHT_PX = 620
SLIDER_X = 0.14
"""The slider starts this far across (the play and pause buttons sit left of it)."""
SLIDER_FONT_PX = 9


@dataclass
class ReplayData:
    """What the replay shows, sampled at REPLAY_FPS: F frames, L link frames."""

    times_s: NDArray[np.float64]          # (F,)
    sample_index: NDArray[np.intp]     # (F,) trajectory rows shown
    links_world: NDArray[np.float64]      # (F, L, 3) base + link frames [m]; L = 0 for the point sim
    obstacle_centers: NDArray[np.float64]  # (F, K, 3) [m]


def replay_data(trial: TrialLike, fps: float = REPLAY_FPS) -> ReplayData:
    """Pose a kinematic arm at each q sampled at `fps` [1/s] and read its link frames [m]."""
    record = as_record(trial)
    traj = record.trajectory
    idx = frame_sample_indices(traj.t, fps)
    centers = np.array([obstacle_centers_at(record, float(traj.t[i])) for i in idx])
    if not record.has_arm:
        return ReplayData(traj.t[idx], idx, np.zeros((len(idx), 0, 3)), centers)
    links = []
    with ReplayScene(record.scenario.obstacles, with_arm=True, floor=False, spec=record.arm_spec) as scene:
        for i in idx:
            scene.set_state(traj.q[i])
            links.append(scene.link_frames_world())
    return ReplayData(traj.t[idx], idx, np.array(links), centers)


def _sphere_surface(go: Any, center: NDArray[np.float64], radius: float, name: str, show_legend: bool) -> Any:
    u = np.linspace(0.0, 2.0 * math.pi, SPHERE_MESH_POINTS)
    v = np.linspace(0.0, math.pi, SPHERE_MESH_POINTS)
    return go.Surface(x=center[0] + radius * np.outer(np.cos(u), np.sin(v)),
                      y=center[1] + radius * np.outer(np.sin(u), np.sin(v)),
                      z=center[2] + radius * np.outer(np.ones_like(u), np.cos(v)),
                      surfacecolor=np.zeros((SPHERE_MESH_POINTS, SPHERE_MESH_POINTS)),
                      colorscale=[[0.0, SPHERE_COLOR], [1.0, SPHERE_COLOR]], showscale=False,
                      opacity=SPHERE_OPACITY, name=name, showlegend=show_legend, hoverinfo="skip")


def _xyz(points: NDArray[np.float64]) -> dict[str, list[float]]:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    return {"x": pts[:, 0].tolist(), "y": pts[:, 1].tolist(), "z": pts[:, 2].tolist()}


def _trail(record: TrialRecord, upto: int) -> NDArray[np.float64]:
    pts = record.trajectory.x[: upto + 1]
    stride = max(1, int(math.ceil(len(pts) / MAX_TRAIL_POINTS)))
    return np.vstack([pts[::stride], pts[-1:]])


def _animated_traces(go: Any, record: TrialRecord, data: ReplayData, f: int) -> list[Any]:
    """Skeleton, trail, end effector, moving obstacles: the traces each frame replaces."""
    i = int(data.sample_index[f])
    mode = record.mode_name(int(record.trajectory.mode[i]))
    following = int(record.trajectory.mode[i]) == int(Mode.FOLLOW_BOUNDARY)
    skeleton = data.links_world[f] if data.links_world.shape[1] else np.zeros((0, 3))
    return [
        go.Scatter3d(**_xyz(skeleton), mode="lines+markers", name="arm (link frames)",
                     line={"color": SKELETON_COLOR, "width": 7}, marker={"size": 4, "color": SKELETON_COLOR}),
        go.Scatter3d(**_xyz(_trail(record, i)), mode="lines", name="EE trail",
                     line={"color": TRAIL_COLOR, "width": 5}),
        go.Scatter3d(**_xyz(record.trajectory.x[i]), mode="markers", name=f"EE: {mode}",
                     marker={"size": 6, "color": FOLLOW_COLOR if following else TRAIL_COLOR,
                             "line": {"color": "black", "width": 1}}),
        go.Scatter3d(**_xyz(data.obstacle_centers[f]), mode="markers", name="obstacle",
                     marker={"size": 5, "color": OBSTACLE_COLOR}),
    ]


def _scene_range(record: TrialRecord, data: ReplayData) -> dict[str, Any]:
    pts = [record.trajectory.x, data.links_world.reshape(-1, 3), record.scenario.start[None],
           record.scenario.target[None]]
    for obstacle, c in zip(record.scenario.obstacles, data.obstacle_centers.transpose(1, 0, 2)):
        r = obstacle.curvature_radius_m + record.scenario.d_min
        pts += [c + r, c - r]
    allp = np.vstack([p for p in pts if len(p)])
    lo, hi = allp.min(axis=0) - SCENE_MARGIN_M, allp.max(axis=0) + SCENE_MARGIN_M
    axes: dict[str, Any] = {}
    for k, name in enumerate("xyz"):
        axes[f"{name}axis"] = {"range": [float(lo[k]), float(hi[k])], "title": f"{name} [m]"}
    span = hi - lo
    axes["aspectmode"] = "manual"
    axes["aspectratio"] = {n: float(span[k] / span.max()) for k, n in enumerate("xyz")}
    base = data.links_world[0, 0] if data.links_world.shape[1] else np.zeros(3)
    axes["camera"] = {"eye": camera_eye(base, record.scenario.target), "up": {"x": 0, "y": 0, "z": 1}}
    return axes


def camera_eye(base_world: NDArray[np.float64], target_world: NDArray[np.float64]) -> dict[str, float]:
    """plotly's camera eye [scene box units]: from the -x side like the video, turned half way
    towards the side of the base -> target line, so the camera never looks along that line (the
    arm would seem to grow out of the target)."""
    reach = np.asarray(target_world, dtype=float)[:2] - np.asarray(base_world, dtype=float)[:2]
    norm = float(np.linalg.norm(reach))
    side = np.array([-reach[1], reach[0]]) / norm if norm > 0.0 else np.array([0.0, -1.0])
    if side[0] > 0.0:                                 # the side facing the -x view
        side = -side
    horizontal = np.array([-1.0, 0.0]) + side
    horizontal *= CAMERA_EYE_HORIZONTAL / float(np.linalg.norm(horizontal))
    return {"x": float(horizontal[0]), "y": float(horizontal[1]), "z": CAMERA_EYE_RISE}


def replay_figure(trial: TrialLike, fps: float = REPLAY_FPS, title: str | None = None) -> Any:
    """A plotly Figure replaying the trial: static scene traces, then the animated ones; a play
    button and a time slider. Opens on the final frame (the whole trail)."""
    import plotly.graph_objects as go

    record = as_record(trial)
    data = replay_data(record, fps)
    traj, scen = record.trajectory, record.scenario
    static: list[Any] = []
    moving = any(o.moving for o in scen.obstacles)
    for k, obstacle in enumerate(scen.obstacles):
        if not moving:
            static.append(_sphere_surface(go, obstacle.center_world, obstacle.curvature_radius_m + scen.d_min,
                                          f"d_min = {scen.d_min:g} m", k == 0))
    static.append(go.Scatter3d(**_xyz(traj.x[:: max(1, len(traj) // MAX_TRAIL_POINTS)]), mode="lines",
                               name="whole path", line={"color": PATH_COLOR, "width": 2}))
    static.append(go.Scatter3d(**_xyz(np.array([scen.start, scen.target])), mode="markers+text",
                               text=["start", "target"], name="start, target",
                               marker={"size": 4, "color": "black", "symbol": "diamond"}))
    sw = switch_indices(traj.mode)
    static.append(go.Scatter3d(**_xyz(traj.x[sw]), mode="markers", name="switch points",
                               marker={"size": 5, "color": SWITCH_COLOR, "symbol": "cross"}))
    n_static = len(static)
    last = len(data.sample_index) - 1
    fig = go.Figure(data=static + _animated_traces(go, record, data, last))
    animated_idx = list(range(n_static, n_static + 4))
    fig.frames = [go.Frame(data=_animated_traces(go, record, data, f), traces=animated_idx, name=str(f))
                  for f in range(len(data.sample_index))]
    step_args = {"mode": "immediate", "frame": {"duration": 0, "redraw": True}, "transition": {"duration": 0}}
    slider = {"active": last, "currentvalue": {"prefix": "t = ", "suffix": " s"}, "pad": {"t": 30},
              "x": SLIDER_X, "len": 1.0 - SLIDER_X, "font": {"size": SLIDER_FONT_PX},
              "steps": [{"method": "animate", "label": f"{data.times_s[f]:.1f}", "args": [[str(f)], step_args]}
                        for f in range(len(data.sample_index))]}
    play = {"type": "buttons", "direction": "left", "showactive": False, "x": 0.0, "y": 0.0, "xanchor": "left",
            "yanchor": "top", "pad": {"t": 45, "r": 10},
            "buttons": [{"label": "play", "method": "animate",
                         "args": [None, {"frame": {"duration": FRAME_DURATION_MS, "redraw": True},
                                         "fromcurrent": False, "transition": {"duration": 0}}]},
                        {"label": "pause", "method": "animate",
                         "args": [[None], {"mode": "immediate", "frame": {"duration": 0, "redraw": False}}]}]}
    fig.update_layout(title=title or record.label, scene=_scene_range(record, data), sliders=[slider],
                      updatemenus=[play], height=FIGURE_HEIGHT_PX, margin={"l": 0, "r": 0, "t": 40, "b": 0},
                      legend={"x": 0.0, "y": 1.0})
    return fig
