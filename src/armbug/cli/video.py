"""`armbug video [run options] --out FILE.mp4|FILE.gif`: render a trial headless with the debug drawing."""

from __future__ import annotations

import argparse
from typing import Any

from ..core.validate import check_output_files
from .common import (
    EXIT_OK,
    add_command_option,
    add_config_options,
    add_quiet,
    add_scenario_options,
    choices_metavar,
    config_from_args,
    scenario_from_args,
    stop_on_signals,
    viz_module,
)

CAMERAS = ("side", "oblique", "top", "wide")


def register(sub: Any) -> None:
    """Add the `video` subcommand."""
    video = sub.add_parser("video", help="render a trial headless to MP4 or GIF with the debug drawing")
    add_scenario_options(video)
    add_config_options(video)
    video.add_argument("--out", required=True, metavar="FILE.mp4|FILE.gif",
                       help="the video file, .mp4 or .gif (required: no default)")
    video.add_argument("--gif", action="store_true", help="with an .mp4: also a small GIF beside it (default: off)")
    add_command_option(video, "fps", 30.0)
    add_command_option(video, "width", 640)
    add_command_option(video, "height", 480)
    video.add_argument("--camera", choices=list(CAMERAS), default="side", metavar=choices_metavar("camera", CAMERAS),
                       help=f"camera preset (one of {', '.join(CAMERAS)}; default side)")
    add_command_option(video, "hold", 0.0)
    add_quiet(video)
    video.set_defaults(func=cmd_video)


def cmd_video(args: argparse.Namespace) -> int:
    """Run the trial, then encode its frames."""
    from ..trial import run_trial_config

    camera, encode, video = viz_module("camera"), viz_module("encode"), viz_module("video")
    out = encode.check_video_path(args.out)             # a bad suffix is bad input before any work
    from ..experiments.progress import TrialProgress, working

    targets = [(out, "--out")] + ([(out.with_suffix(".gif"), "--gif")] if args.gif and out.suffix != ".gif" else [])
    check_output_files(targets, [args.scenario] if args.scenario else [])   # folder exists, writable, no alias
    config = config_from_args(args)
    scenario = scenario_from_args(args, config.arm())
    with stop_on_signals():                             # SIGTERM unwinds: the temporary video is removed
        with working("video: simulating the trial", enabled=not args.quiet):
            result = run_trial_config(scenario, config, seed=args.seed)
        total = video.planned_frames(result, out, fps=args.fps, gif=args.gif, hold_s=args.hold)
        bar = TrialProgress("video: frames", total, "", enabled=not args.quiet, unit="frames")
        try:
            info = video.render_trial_video(result, out, fps=args.fps, width=args.width, height=args.height,
                                            camera=camera.camera_preset(args.camera), gif=args.gif,
                                            hold_s=args.hold, on_frame=lambda: bar.advance(False))
        finally:
            bar.close()
    print(result.summary_line())
    for made in (info, info.gif):
        if made is not None:
            print(f"{made.path}: {made.frames} frames, {made.width_px}x{made.height_px} at {made.fps:g} fps, "
                  f"rendered in {made.wall_time_s:.1f} s")
    return EXIT_OK
