"""`armbug run` (one trial, optionally into DIR) and `armbug scenario` (print a scenario's JSON)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from contextlib import nullcontext
from functools import partial
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..core.orientation import check_quaternion
from ..core.scenario import Scenario
from ..core.validate import check_output_folder_files, commit_files
from .common import (
    EXIT_OK,
    add_arm_options,
    add_config_options,
    add_quiet,
    add_scenario_options,
    arm_from_args,
    config_from_args,
    finite_float,
    native_stdout_to_stderr,
    remove_stale_plots,
    scenario_from_args,
)


def register(sub: Any) -> None:
    """Add the `run` and `scenario` subcommands."""
    run = sub.add_parser("run", help="run one trial")
    add_scenario_options(run)
    add_config_options(run)
    run.add_argument("--target-orientation", nargs=4, type=finite_float, metavar=("X", "Y", "Z", "W"),
                     dest="target_orientation",
                     help="the end effector's orientation at the target, a unit quaternion in the world "
                          "frame (a secondary task of --controller qp; default: the scenario's, else free)")
    run.add_argument("--out", metavar="DIR",
                     help="write scenario.json, trajectory.npz, result.json here (default: nowhere)")
    run.add_argument("--gui", action="store_true", help="PyBullet GUI with the live debug drawing, in real time; "
                                                        "needs a display (default: off, headless)")
    run.add_argument("--json", action="store_true",
                     help="print the result JSON instead of a summary line (default: off)")
    run.set_defaults(func=cmd_run)

    scen = sub.add_parser("scenario", help="print a scenario's JSON")
    add_scenario_options(scen)
    add_quiet(scen)
    add_arm_options(scen)
    scen.set_defaults(func=cmd_scenario)


def cmd_run(args: argparse.Namespace) -> int:
    """One trial: a summary line (or the result JSON); with --out, the three files."""
    from ..trial import TrialObserver, run_trial_config

    if args.gui and args.sim != "point":          # the point sim opens no window
        check_display()
    config = config_from_args(args)
    scenario = with_target_orientation(scenario_from_args(args, config.arm()), args.target_orientation)
    out_dir = None if args.out is None else check_output_folder_files(
        args.out, RUN_FILES, "--out", [args.scenario] if args.scenario else [])   # every target, before the trial
    observers: list[TrialObserver] = []
    if args.gui:
        from ..viz.debug import DebugDrawer

        observers.append(DebugDrawer())
    with native_stdout_to_stderr() if args.gui else nullcontext():      # PyBullet's GUI banner
        result = run_trial_config(scenario, config, seed=args.seed, gui=args.gui, observers=observers)
    result_dict = result.to_dict()
    result_dict["suite"] = None if args.scenario else args.suite
    if out_dir is not None:                    # the three files together: all of them or none
        texts = {"scenario.json": scenario.to_json() + "\n", "result.json": json.dumps(result_dict, indent=2) + "\n"}
        commit_files([(out_dir / "scenario.json", partial(_write_text, texts["scenario.json"])),
                      (out_dir / "trajectory.npz", result.trajectory.save_npz),
                      (out_dir / "result.json", partial(_write_text, texts["result.json"]))], "--out")
        remove_stale_plots(out_dir)
    print(json.dumps(result_dict, indent=2) if args.json else result.summary_line())
    return EXIT_OK


RUN_FILES = ("scenario.json", "trajectory.npz", "result.json")
"""What `run --out DIR` writes into DIR."""


def _write_text(text: str, path: Path) -> None:
    path.write_text(text, encoding="utf-8")
def with_target_orientation(scenario: Scenario, quaternion: list[float] | None) -> Scenario:
    """The scenario with --target-orientation's quaternion [x, y, z, w] (checked), if given."""
    if quaternion is None:
        return scenario
    if scenario.dim != 3:
        raise InputError("--target-orientation", "is for an arm's 3-D scenario")
    return dataclasses.replace(scenario, target_orientation=check_quaternion(quaternion, "--target-orientation"))


def check_display() -> None:
    """--gui needs a display: on Linux (X11 or Wayland) an unset DISPLAY is bad input, said in one line
    with the way to get a virtual one, before PyBullet prints its own output and fails."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError("--gui", "needs a display and DISPLAY is not set; run it under a virtual one: "
                                  "xvfb-run -a armbug run --gui ...")


def cmd_scenario(args: argparse.Namespace) -> int:
    """Print the scenario's JSON (a slow suite's generation shows progress on stderr)."""
    from ..experiments.progress import working

    label = f"{args.suite}-{args.seed} (suite {args.suite}, seed {args.seed})"
    with working(f"scenario: generating {label}", enabled=not args.quiet):
        scenario = scenario_from_args(args, arm_from_args(args))
    print(scenario.to_json())
    return EXIT_OK
