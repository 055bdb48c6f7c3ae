"""How long does a headless video of a 10-second trial take? (issue 5: well under a minute on 2 cores)

    python benchmarks/render_video.py [--out DIR] [--fps 30] [--width 640] [--height 480] [--gif]

The trial: boundary-following on seed 0 (kinematic sim) with its speed cap lowered to
SLOW_SPEED_M_S so that the ~0.8 m path takes about 10 s, capped at TRIAL_TIME_S. It is rendered
with PyBullet's CPU renderer at the given size and frame rate, the write-up's drawing composited,
and encoded to H.264 MP4 (and optionally the small GIF). Prints the wall times, frames, the frame
rate achieved and the core count.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import armbug
from armbug.viz.video import render_trial_video

TRIAL_TIME_S = 10.0
SLOW_SPEED_M_S = 0.08
"""Speed cap [m/s] that stretches seed 0's ~0.8 m path to about 10 s."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="folder for the video (default: a temporary folder)")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--gif", action="store_true", help="also write the small GIF")
    args = parser.parse_args()

    start = time.perf_counter()
    result = armbug.run_trial(armbug.seed_scenario(0), planner="boundary-following", sim="kinematic",
                              planner_params={"max_speed": SLOW_SPEED_M_S}, max_time=TRIAL_TIME_S)
    trial_wall = time.perf_counter() - start
    out_dir = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="armbug-video-"))
    info = render_trial_video(result, out_dir / "trial.mp4", fps=args.fps, width=args.width, height=args.height,
                              gif=args.gif)
    print(f"trial: {result.summary_line()} (simulated in {trial_wall:.2f} s)")
    print(f"video: {info.path} {info.width_px}x{info.height_px}, {info.frames} frames at {info.fps:g} fps "
          f"({info.video_duration_s:.2f} s), {info.path.stat().st_size / 1e6:.2f} MB")
    print(f"render + encode wall time: {info.wall_time_s:.2f} s, {info.frames / info.wall_time_s:.1f} frames/s "
          f"achieved, {info.wall_time_s / info.trial_duration_s:.2f} s per simulated second")
    if info.gif is not None:
        print(f"gif: {info.gif.path} {info.gif.width_px}x{info.gif.height_px}, {info.gif.frames} frames, "
              f"{info.gif.path.stat().st_size / 1e6:.2f} MB, {info.gif.wall_time_s:.2f} s")
    print(f"cores: os.cpu_count() = {os.cpu_count()}")


if __name__ == "__main__":
    main()
