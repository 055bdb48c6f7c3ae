"""Headless video of a trial: PyBullet's CPU renderer (DIRECT client, ER_TINY_RENDERER), the
write-up's drawing composited in image space, encoded by imageio (MP4: libx264 + yuv420p via
imageio-ffmpeg; GIF: imageio's Pillow plugin).

Frame schedule: a trial of duration D [s] (its last recorded time) at `fps` gives
N = round(D * fps) + 1 frames; frame k shows the recorded sample nearest to min(k / fps, D)
and the last frame the final sample, so the first frame is the start and the video plays about
D + 1/fps seconds (plus `hold_s` [s] of repeated final frame: N + round(hold_s * fps) frames in
all). `records.frame_sample_indices` gives each frame's trajectory row.

    from armbug.viz.video import render_trial_video
    info = render_trial_video(result, "bf.mp4", gif=True)   # also bf.gif, small
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.errors import InputError
from ..core.validate import printable
from .camera import CameraSpec, project_world_to_pixels
from .encode import MP4_PIXEL_FORMAT, YUV420_BLOCK_PX, check_video_path, write_video
from .overlay import OverlayStyle, TrialOverlay
from .records import TrialLike, TrialRecord, as_record, frame_sample_indices, obstacle_centers_at
from .scene import ReplayScene

DEFAULT_FPS = 30.0
DEFAULT_WIDTH_PX = 640
DEFAULT_HEIGHT_PX = 480
GIF_FPS = 10.0
"""A GIF's frame rate when it is written beside an MP4 (or by default for a .gif) [1/s]."""
GIF_SCALE = 0.5
"""A GIF beside an MP4 is this fraction of the MP4's width and height."""
MAX_DIMENSION_PX = 4096


@dataclass
class VideoInfo:
    """What `render_trial_video` wrote."""

    path: Path
    frames: int          # frames rendered (a GIF stores identical consecutive frames, e.g. the hold, once)
    width_px: int
    height_px: int
    fps: float
    trial_duration_s: float
    wall_time_s: float
    sample_index: NDArray[np.intp] = field(repr=False)     # (frames,) trajectory row shown by each frame
    ee_pixels_px: NDArray[np.float64] = field(repr=False)     # (frames, 2) projected EE (u, v) per frame [px]
    gif: VideoInfo | None = None                     # the small GIF written beside an MP4

    @property
    def video_duration_s(self) -> float:
        """Playing time of the video [s]: frames / fps."""
        return self.frames / self.fps


def frame_count(duration_s: float, fps: float, hold_s: float = 0.0) -> int:
    """Frames of a trial lasting `duration_s` [s]: round(D fps) + 1 + round(hold_s fps)."""
    return int(round(duration_s * fps)) + 1 + int(round(hold_s * fps))


def ee_pixels_per_frame(trial: TrialLike, fps: float = DEFAULT_FPS, width_px: int = DEFAULT_WIDTH_PX,
                        height_px: int = DEFAULT_HEIGHT_PX, camera: CameraSpec | None = None,
                        hold_s: float = 0.0) -> NDArray[np.float64]:
    """Projected end-effector pixel (u, v) of each video frame, shape (N, 2) [px]."""
    record = as_record(trial)
    idx = frame_sample_indices(record.trajectory.t, fps, hold_s)
    return project_world_to_pixels(record.trajectory.x[idx], camera or CameraSpec(), width_px, height_px)


def caption_text(record: TrialRecord, index: int) -> str:
    """The frame's caption: planner, sim, scenario; mode and time (and the ending on the last sample)."""
    traj = record.trajectory
    line2 = f"{record.mode_name(int(traj.mode[index]))}   t = {float(traj.t[index]):5.2f} s"
    if index == len(traj) - 1:
        line2 += f"   {record.status}"
    return f"{record.planner} [{record.sim}]  {printable(record.scenario.name)}\n{line2}"


def _check_size(width_px: int, height_px: int, even: bool) -> None:
    for name, value in (("width", width_px), ("height", height_px)):
        if not isinstance(value, (int, np.integer)) or not 0 < value <= MAX_DIMENSION_PX:
            raise InputError(name, f"must be an integer in 1..{MAX_DIMENSION_PX} [px], got {value!r}")
        if even and value % YUV420_BLOCK_PX:
            raise InputError(name, f"must be even for {MP4_PIXEL_FORMAT} MP4, got {value}")


def render_trial_frames(trial: TrialLike, fps: float = DEFAULT_FPS, width_px: int = DEFAULT_WIDTH_PX,
                        height_px: int = DEFAULT_HEIGHT_PX, camera: CameraSpec | None = None,
                        style: OverlayStyle | None = None, hold_s: float = 0.0,
                        floor: bool = True) -> Iterator[NDArray[np.uint8]]:
    """Every video frame, (height, width, 3) uint8, with the drawing composited; one PyBullet
    DIRECT client for the whole generator (closed when it is exhausted or closed)."""
    record = as_record(trial)
    camera = camera or CameraSpec()
    _check_size(width_px, height_px, even=False)
    if record.trajectory.dim == 2:                  # from above, the camera fitted to the scene
        from .video_plane import render_plane_frames

        yield from render_plane_frames(record, fps, width_px, height_px, hold_s, caption_text)
        return
    indices = frame_sample_indices(record.trajectory.t, fps, hold_s)
    overlay = TrialOverlay(record, camera, width_px, height_px, style)
    traj = record.trajectory
    scene = ReplayScene(record.scenario.obstacles, with_arm=record.has_arm, floor=floor,
                        spec=record.arm_spec if record.has_arm else None)
    try:
        last = -1
        cached = np.zeros((height_px, width_px, 3), dtype=np.uint8)    # replaced by the first frame
        for i in indices:
            if i != last:
                scene.set_state(traj.q[i] if record.has_arm else None,
                                obstacle_centers_at(record, float(traj.t[i])))
                frame = scene.render_rgb(camera, width_px, height_px)
                cached = overlay.draw(frame, int(i), caption_text(record, int(i)))
                last = int(i)
            yield cached
    finally:
        scene.close()


def render_trial_video(trial: TrialLike, out_path: str | Path, fps: float = DEFAULT_FPS,
                       width: int = DEFAULT_WIDTH_PX, height: int = DEFAULT_HEIGHT_PX,
                       camera: CameraSpec | None = None, gif: bool = False, gif_fps: float = GIF_FPS,
                       gif_scale: float = GIF_SCALE, style: OverlayStyle | None = None,
                       hold_s: float = 0.0, on_frame: Callable[[], None] | None = None) -> VideoInfo:
    """Render `trial` (a TrialResult, TrialRecord or run folder) to `out_path`.

    `.mp4`: H.264 (libx264, yuv420p; width and height even) at `fps` [1/s], `width` x `height`
    [px]; with `gif=True` also a small GIF beside it (same stem, `.gif`, at `gif_fps` and
    `gif_scale` of the size). `.gif`: only the GIF, at `gif_fps` and `gif_scale` of the size.
    `hold_s` [s] repeats the final frame at the end. Camera: `CameraSpec()` (from -x at the
    x = -0.4 plane) unless given; see camera.CAMERA_PRESETS. `on_frame` is called after each
    frame is encoded (progress: `planned_frames` of them). Returns what was written."""
    out_path = check_video_path(out_path)
    if not (np.isfinite(gif_scale) and 0.0 < gif_scale <= 1.0):
        raise InputError("gif_scale", f"must be in (0, 1], got {gif_scale}")
    record = as_record(trial)
    camera = camera or CameraSpec()
    if out_path.suffix.lower() == ".gif":
        return _render_gif(record, out_path, gif_fps, width, height, gif_scale, camera, style, hold_s, on_frame)
    _check_size(width, height, even=True)
    start = time.perf_counter()
    indices = frame_sample_indices(record.trajectory.t, fps, hold_s)
    frames = _counted(render_trial_frames(record, fps, width, height, camera, style, hold_s), on_frame)
    count = write_video(out_path, frames, fps)
    info = VideoInfo(path=out_path, frames=count, width_px=width, height_px=height, fps=float(fps),
                     trial_duration_s=record.duration_s, wall_time_s=time.perf_counter() - start,
                     sample_index=indices,
                     ee_pixels_px=_ee_pixels(record, indices, camera, width, height))
    if gif:
        info.gif = _render_gif(record, out_path.with_suffix(".gif"), gif_fps, width, height, gif_scale,
                               camera, style, hold_s, on_frame)
    return info


def planned_frames(trial: TrialLike, out_path: str | Path, fps: float = DEFAULT_FPS, gif: bool = False,
                   gif_fps: float = GIF_FPS, hold_s: float = 0.0) -> int:
    """How many frames render_trial_video will encode (the MP4's and the GIF's)."""
    t = as_record(trial).trajectory.t
    if Path(out_path).suffix.lower() == ".gif":
        return len(frame_sample_indices(t, gif_fps, hold_s))
    return len(frame_sample_indices(t, fps, hold_s)) + (len(frame_sample_indices(t, gif_fps, hold_s)) if gif else 0)


def _counted(frames: Iterator[NDArray[np.uint8]], on_frame: Callable[[], None] | None) -> Iterator[NDArray[np.uint8]]:
    """`frames`, calling `on_frame` after each one is taken."""
    for frame in frames:
        yield frame
        if on_frame is not None:
            on_frame()


MAX_GIF_BYTES = 2**31
"""A GIF's frames are collected in memory before encoding (Pillow): more than 2 GiB of RGB frames
[bytes] is bad input (e.g. an hour-long trial), not a MemoryError."""
RGB_BYTES = 3


def check_gif_memory(frames: int, width_px: int, height_px: int) -> None:
    """InputError when `frames` RGB frames of width x height [px] exceed MAX_GIF_BYTES."""
    need = frames * width_px * height_px * RGB_BYTES
    if need > MAX_GIF_BYTES:
        raise InputError("--out", f"a GIF of {frames} frames at {width_px}x{height_px} px needs {need / 2**30:.1f} GiB "
                                  f"of frames in memory (at most {MAX_GIF_BYTES / 2**30:g} GiB); write an .mp4 "
                                  "(streamed) or a shorter trial")


def _render_gif(record: TrialRecord, path: Path, fps: float, width: int, height: int, scale: float,
                camera: CameraSpec, style: OverlayStyle | None, hold_s: float,
                on_frame: Callable[[], None] | None = None) -> VideoInfo:
    start = time.perf_counter()
    w, h = max(1, int(round(width * scale))), max(1, int(round(height * scale)))
    _check_size(w, h, even=False)
    indices = frame_sample_indices(record.trajectory.t, fps, hold_s)
    check_gif_memory(len(indices), w, h)             # a GIF's frames are held in memory: refuse before rendering
    count = write_video(path, _counted(render_trial_frames(record, fps, w, h, camera, style, hold_s), on_frame), fps)
    return VideoInfo(path=path, frames=count, width_px=w, height_px=h, fps=float(fps),
                     trial_duration_s=record.duration_s, wall_time_s=time.perf_counter() - start,
                     sample_index=indices,
                     ee_pixels_px=_ee_pixels(record, indices, camera, w, h))


def _ee_pixels(record: TrialRecord, indices: NDArray[np.intp], camera: CameraSpec, width: int,
               height: int) -> NDArray[np.float64]:
    """The reference point's pixel per frame [px] (2-D: through the fitted top camera, at z = 0)."""
    x = record.trajectory.x[indices]
    if record.trajectory.dim == 2:
        from .video_plane import plane_camera

        camera = plane_camera(record, width, height)
        x = np.column_stack([x, np.zeros(len(x))])
    return project_world_to_pixels(x, camera, width, height)
