"""An animated 3-D explainer of the boundary-following geometry (matplotlib frames -> GIF or MP4).

On the d_min sphere (radius r round a point obstacle) a fixed random rotation R (drawn as the
planner draws it, `armbug.geometry.random_rotation`) turns the outward normal n into R n; the
cross product t = normalize(n x R n) is tangent to the sphere. Two ways to use it, integrated
here in pure numpy from the same entry point n0 with the same first step:

* plane fixed at entry (the write-up's fix, what the planner does): the motion stays in the plane
  through the centre spanned by n0 and t0 = t(n0) -- a "longitudinal" great circle;
* tangent recomputed every step from the current normal: dn/ds = t(n), which spirals into the
  fixed point of R (its axis, where R n = n and the tangent is undefined).

Each frame shows the sphere, the fixed plane, both paths so far, and at the great-circle point
its tangent plane, the normal n, the direction R n and the tangent followed.

    make_explainer("docs/explainer.gif", seed=0)
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..core.errors import InputError
from ..core.geometry import random_rotation
from ..core.scenario import D_MIN_M
from .encode import check_video_path, write_video

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.axes3d import Axes3D

DEFAULT_FRAMES = 72
DEFAULT_FPS = 12.0
DEFAULT_WIDTH_PX = 480
DEFAULT_HEIGHT_PX = 400
DPI = 100
"""Figure resolution [dots per inch]: the frame is width_px x height_px pixels."""
TOTAL_ARC_RAD = 1.6 * math.pi
"""How far along both paths the animation goes [rad of arc on the sphere]."""
STEPS_PER_FRAME = 20
"""Integration steps of the recomputed-tangent path per frame."""
ENTRY_NORMAL = np.array([0.0, -0.65, 0.76])
"""Where following begins (obstacle -> end effector), roughly the seed suite's approach direction."""
PLANE_DISK_SCALE = 1.25
"""The fixed plane is drawn as a disk this many radii wide."""
TANGENT_PATCH_SCALE = 0.35
"""Half-size of the tangent-plane patch [sphere radii]."""
ARROW_SCALE = 0.5
"""Arrow length [sphere radii]."""
AXIS_LIMIT_SCALE = 1.3
SPHERE_MESH_POINTS = 21
"""Meridians and parallels of the sphere's wireframe."""
DISK_POINTS = 73
"""Vertices round the fixed plane's disk (one every 5 deg)."""
AZIMUTH_START_DEG = -60.0
AZIMUTH_SWEEP_DEG = 0.0
"""The view turns this much over the animation [deg] (0: a still view, which also keeps the GIF small)."""
ELEVATION_DEG = 20.0
VIEW_ZOOM = 1.6
"""matplotlib's 3-D zoom: the sphere fills the frame."""
TITLE_TOP = 0.88
"""The 3-D axes fill the frame below this fraction of its height (the title sits above)."""
GREAT_CIRCLE_COLOR = "#1f77b4"
SPIRAL_COLOR = "#ff7f0e"
RN_COLOR = "#9467bd"
NORMAL_COLOR = "black"
PATCH_COLOR = "#2ca02c"
PARALLEL_EPS = 1e-9


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    norm = float(np.linalg.norm(v))
    if norm < PARALLEL_EPS:
        raise InputError("explainer", "degenerate direction (R n parallel to n at the entry point)")
    return v / norm


def tangent_from_rotation(n: NDArray[np.float64], rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """t = normalize(n x R n), tangent to the sphere at unit normal n, shape (3,)."""
    return _unit(np.cross(n, rotation @ n))


def rotation_axis(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit axis (3,) of a rotation matrix (any unit vector for the identity)."""
    w = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]],
                 dtype=np.float64)
    if np.linalg.norm(w) > PARALLEL_EPS:
        return w / float(np.linalg.norm(w))
    values, vectors = np.linalg.eigh(rotation + rotation.T)     # angle 0 or pi: the eigenvalue-2 vector
    return vectors[:, int(np.argmax(values))]


@dataclass
class ExplainerPaths:
    """Unit normals (N, 3) along both paths at equal arc lengths s [rad] (N,)."""

    s_rad: NDArray[np.float64]
    great_circle: NDArray[np.float64]
    spiral: NDArray[np.float64]
    rotation: NDArray[np.float64]
    plane_normal: NDArray[np.float64]        # (3,) normal of the plane fixed at entry


def explainer_paths(seed: int = 0, total_arc_rad: float = TOTAL_ARC_RAD, samples: int = DEFAULT_FRAMES,
                    steps_per_sample: int = STEPS_PER_FRAME) -> ExplainerPaths:
    """Both paths from ENTRY_NORMAL with R = random_rotation(default_rng(seed)). The spiral is
    integrated with unit-speed Euler steps renormalised onto the sphere (step total/(samples-1)
    /steps_per_sample [rad]); the great circle is exact."""
    if samples < 2 or steps_per_sample < 1:
        raise InputError("frames", f"need at least 2 frames and 1 step per frame, got {samples}, {steps_per_sample}")
    rotation = random_rotation(np.random.default_rng(seed))
    n0 = _unit(ENTRY_NORMAL)
    t0 = tangent_from_rotation(n0, rotation)
    s = np.linspace(0.0, total_arc_rad, samples)
    great = np.cos(s)[:, None] * n0 + np.sin(s)[:, None] * t0
    spiral = np.empty((samples, 3))
    spiral[0] = n = n0
    ds = total_arc_rad / (samples - 1) / steps_per_sample
    for k in range(1, samples):
        for _ in range(steps_per_sample):
            cross = np.cross(n, rotation @ n)
            norm = float(np.linalg.norm(cross))
            if norm < PARALLEL_EPS:           # reached R's axis: the tangent is undefined, stay
                break
            n = n + ds * cross / norm
            n = n / np.linalg.norm(n)
        spiral[k] = n
    return ExplainerPaths(s_rad=s, great_circle=great, spiral=spiral, rotation=rotation,
                          plane_normal=_unit(np.cross(n0, t0)))


def _arrow(ax: Axes3D, origin: NDArray[np.float64], vector: NDArray[np.float64], color: str,
           label: str | None = None) -> None:
    """An arrow `vector` [m] from `origin` [m]."""
    ax.quiver(*origin, *vector, color=color, linewidth=2.0, arrow_length_ratio=0.2, label=label)


@dataclass
class _StaticGeometry:
    """What every frame draws the same, in metres: the sphere's mesh, the fixed plane's disk and
    the point of R's axis on the sphere where the spiral ends."""

    sphere: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]   # (M, M) x, y, z
    disk: NDArray[np.float64]          # (DISK_POINTS, 3)
    sink: NDArray[np.float64]          # (3,)


def _static_geometry(paths: ExplainerPaths, radius_m: float) -> _StaticGeometry:
    """The sphere of `radius_m` [m], the fixed plane's disk and the sink of the spiral."""
    r = radius_m
    u = np.linspace(0.0, 2.0 * math.pi, SPHERE_MESH_POINTS)
    v = np.linspace(0.0, math.pi, SPHERE_MESH_POINTS)
    sphere = (r * np.outer(np.cos(u), np.sin(v)), r * np.outer(np.sin(u), np.sin(v)),
              r * np.outer(np.ones_like(u), np.cos(v)))
    e1 = paths.great_circle[0]
    e2 = np.cross(paths.plane_normal, e1)
    ang = np.linspace(0.0, 2.0 * math.pi, DISK_POINTS)
    disk = PLANE_DISK_SCALE * r * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
    sink = rotation_axis(paths.rotation)
    if float(sink @ paths.spiral[-1]) < 0.0:
        sink = -sink
    return _StaticGeometry(sphere=sphere, disk=disk, sink=r * sink)


def _draw_static(ax: Axes3D, static: _StaticGeometry) -> None:
    """The sphere, the obstacle at its centre and the fixed plane."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax.plot_wireframe(*static.sphere, color="gray", alpha=0.25, linewidth=0.5)
    ax.scatter([0.0], [0.0], [0.0], color="#8b0000", s=25)
    ax.add_collection3d(Poly3DCollection([static.disk], facecolor=GREAT_CIRCLE_COLOR, alpha=0.08,
                                         edgecolor=GREAT_CIRCLE_COLOR, linewidth=0.5))


def _draw_great_circle_point(ax: Axes3D, paths: ExplainerPaths, k: int, r: float) -> None:
    """At the great circle's sample k on the sphere of radius r [m]: the tangent plane, n, R n and
    the tangent followed along the fixed plane."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    n = paths.great_circle[k]
    x = r * n
    t_fixed = np.cross(paths.plane_normal, n)          # motion along the fixed plane
    a, b = t_fixed, np.cross(n, t_fixed)               # the tangent plane at x
    half = TANGENT_PATCH_SCALE * r
    patch = [x + half * (sa * a + sb * b) for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    ax.add_collection3d(Poly3DCollection([patch], facecolor=PATCH_COLOR, alpha=0.25, edgecolor=PATCH_COLOR))
    _arrow(ax, x, ARROW_SCALE * r * n, NORMAL_COLOR, "normal n")
    _arrow(ax, x, ARROW_SCALE * r * (paths.rotation @ n), RN_COLOR, "R n (fixed random rotation)")
    _arrow(ax, x, ARROW_SCALE * r * t_fixed, GREAT_CIRCLE_COLOR, None)
    ax.scatter(*x, color=GREAT_CIRCLE_COLOR, s=30, depthshade=False)


def _draw_spiral_point(ax: Axes3D, paths: ExplainerPaths, k: int, r: float) -> None:
    """At the spiral's sample k on the sphere of radius r [m]: the recomputed tangent n x R n."""
    ns = paths.spiral[k]
    cross = np.cross(ns, paths.rotation @ ns)
    if np.linalg.norm(cross) > PARALLEL_EPS:
        _arrow(ax, r * ns, ARROW_SCALE * r * _unit(cross), SPIRAL_COLOR, "t = n x R n, recomputed")
    ax.scatter(*(r * ns), color=SPIRAL_COLOR, s=30, depthshade=False)


def _set_view(ax: Axes3D, r: float, k: int, count: int) -> None:
    """Equal limits round the sphere of radius r [m], no axes, the view of frame k of count."""
    lim = AXIS_LIMIT_SCALE * r
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=VIEW_ZOOM)
    ax.set_axis_off()
    ax.view_init(elev=ELEVATION_DEG, azim=AZIMUTH_START_DEG + AZIMUTH_SWEEP_DEG * k / max(count - 1, 1))


def _draw_frame(fig: Figure, paths: ExplainerPaths, static: _StaticGeometry, k: int, r: float) -> None:
    """Frame k on a cleared figure: both paths so far and the vectors at their current points."""
    fig.clear()
    ax: Axes3D = fig.add_axes((0.0, 0.0, 1.0, TITLE_TOP), projection="3d")
    _draw_static(ax, static)
    ax.plot(*(r * paths.great_circle[: k + 1]).T, color=GREAT_CIRCLE_COLOR, linewidth=2.5,
            label="plane fixed at entry: great circle")
    ax.plot(*(r * paths.spiral[: k + 1]).T, color=SPIRAL_COLOR, linewidth=2.5,
            label="tangent recomputed each step: spiral")
    _draw_great_circle_point(ax, paths, k, r)
    _draw_spiral_point(ax, paths, k, r)
    ax.scatter(*static.sink, color=RN_COLOR, marker="*", s=120, depthshade=False,
               label="axis of R: where the spiral ends")
    _set_view(ax, r, k, len(paths.s_rad))
    ax.legend(loc="lower left", fontsize="x-small", framealpha=0.8)
    fig.suptitle(f"Boundary following on the d_min = {r:g} m sphere (green: tangent plane)\n"
                 f"arc s = {math.degrees(paths.s_rad[k]):5.1f} deg", fontsize="small")


def _frames(paths: ExplainerPaths, radius_m: float, width_px: int, height_px: int) -> Iterator[NDArray[np.uint8]]:
    """Each sample of `paths` drawn on the sphere of `radius_m` [m], (height_px, width_px, 3) RGB."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI)
    static = _static_geometry(paths, radius_m)
    for k in range(len(paths.s_rad)):
        _draw_frame(fig, paths, static, k, radius_m)
        buf = io.BytesIO()
        fig.savefig(buf, format="rgba", dpi=DPI)          # raw RGBA, exactly the figure's pixels
        rgba = np.frombuffer(buf.getvalue(), dtype=np.uint8)
        yield rgba.reshape(height_px, width_px, 4)[:, :, :3].copy()


def explainer_frames(seed: int = 0, frames: int = DEFAULT_FRAMES, width_px: int = DEFAULT_WIDTH_PX,
                     height_px: int = DEFAULT_HEIGHT_PX, radius_m: float = D_MIN_M) -> Iterator[NDArray[np.uint8]]:
    """The explainer's frames, (height, width, 3) uint8 each."""
    paths = explainer_paths(seed, samples=frames)
    return _frames(paths, radius_m, width_px, height_px)


def make_explainer(out_path: str | Path, seed: int = 0, frames: int = DEFAULT_FRAMES, fps: float = DEFAULT_FPS,
                   width_px: int = DEFAULT_WIDTH_PX, height_px: int = DEFAULT_HEIGHT_PX,
                   radius_m: float = D_MIN_M) -> Path:
    """Write the explainer animation to `out_path` (.gif or .mp4; MP4 needs even sizes) with
    `frames` frames at `fps` [1/s], `width_px` x `height_px` [px]; R from `seed`. Returns the path."""
    out_path = check_video_path(out_path)
    write_video(out_path, explainer_frames(seed, frames, width_px, height_px, radius_m), fps)
    return out_path
