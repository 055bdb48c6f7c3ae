"""The pictures of docs/results/plane.md: top-down paths of every planner on one scenario of each
2-D suite (ideal point), and the Husky's boundary following round a U with its footprints.

    python benchmarks/plane_figures.py [--out docs/media]

Writes plane_<suite>.png (all four planners, the point) and plane_husky_u.png (boundary-following,
the Husky in PyBullet, concave-2d seed 0); prints each trial's summary line.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import armbug
from armbug.viz.figures import save_figure
from armbug.viz.plots_plane import figure_plane_paths, figure_plane_run

PLANNERS = ("go-to-goal", "potential-field", "boundary-following", "bug2")
CASES = (("seed-2d", 0), ("clutter-2d", 1), ("concave-2d", 0), ("concave-2d", 1))
MAX_TIME_S = 90.0
"""As benchmarks/plane_bench.sh: paths round a U take up to ~40 s at 0.5 m/s."""


def main() -> None:
    """Run the trials and write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/media", help="folder for the PNG files")
    out = Path(parser.parse_args().out)
    for suite, seed in CASES:
        scenario = armbug.make_scenario(suite, seed)
        results = [armbug.run_trial(scenario, planner=p, sim="point", max_time=MAX_TIME_S) for p in PLANNERS]
        for result in results:
            print(result.summary_line())
        fig = figure_plane_paths(results, title=f"{scenario.name}, ideal point robot (d_min = {scenario.d_min} m)")
        save_figure(fig, out, f"plane_{suite}_{seed}", ("png",))
    husky = armbug.run_trial(armbug.make_scenario("concave-2d", 0), sim="dynamic", max_time=MAX_TIME_S)
    print(husky.summary_line(), f"min body clearance {husky.metrics['min_clearance_body']:.3f} m")
    save_figure(figure_plane_run(husky), out, "plane_husky_u", ("png",))


if __name__ == "__main__":
    main()
