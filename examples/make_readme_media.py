"""Make the README's pictures into docs/media/ (or OUT): a GIF of boundary-following going round the
obstacle, the three planners' clearances, the boundary-following explainer, and a trial's plots.

    python examples/make_readme_media.py [OUT]      # ~30 s on 2 cores

Every picture comes from the library calls the CLI uses (armbug.viz.*); the numbers in them from
the trials run here (seed 0 of the seed suite).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import armbug
from armbug.planners import PLANNERS
from armbug.viz.camera import camera_preset
from armbug.viz.explainer import make_explainer
from armbug.viz.plots import plot_planner_clearances, plot_run
from armbug.viz.video import render_trial_video

SEED = 0
SIM = "dynamic"
"""The write-up's setting (and `armbug run`'s default)."""
GIF_CAMERA = "side"
"""From -x at the x = -0.4 plane, where the default (`up`) tangent's detour over the top lies."""
GIF_SCALE = 0.75
"""480 x 360 px: the video's 640 x 480 scaled."""
HOLD_S = 1.0
"""The GIF rests this long [s] on the final frame before it loops."""


def run_planners(scenario: armbug.Scenario, sim: str = SIM, planners: Sequence[str] = tuple(PLANNERS),
                 **trial_kwargs: Any) -> dict[str, armbug.TrialResult]:
    """One trial per planner on `scenario` (same seed), by planner name: what the planners'
    clearance plot is drawn from (viz draws records; it never runs a trial)."""
    return {p: armbug.run_trial(scenario, planner=p, sim=sim, **trial_kwargs) for p in planners}


def main(out_dir: Path) -> None:
    """Write every README picture into `out_dir`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    scenario = armbug.seed_scenario(SEED)
    bf = armbug.run_trial(scenario, planner="boundary-following", sim=SIM)
    print(bf.summary_line())
    gif = render_trial_video(bf, out_dir / "boundary_following.gif", camera=camera_preset(GIF_CAMERA),
                             gif_scale=GIF_SCALE, hold_s=HOLD_S)
    print(f"{gif.path}: {gif.frames} frames {gif.width_px}x{gif.height_px}, {gif.path.stat().st_size / 1e6:.2f} MB")
    for path in plot_planner_clearances(run_planners(scenario, SIM), out_dir):
        print(path)
    for path in plot_run(bf, out_dir, prefix="bf_"):
        print(path)
    explainer = make_explainer(out_dir / "explainer.gif", seed=SEED)
    print(f"{explainer}: {explainer.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "docs" / "media")
