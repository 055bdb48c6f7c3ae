"""Plots of a trial, of a bench folder or sweep store, and of several planners side by side
(matplotlib, PNG and SVG): the one place to import them from, and `armbug plot PATH`.

matplotlib is imported by the plot modules only (never at `import armbug`), and only its object
API is used, so calling these functions leaves a user's interactive matplotlib alone.

Modules, one concept each:

* `figures`       -- shared style (formats, DPI, colours) and saving a figure.
* `plots_trial`   -- one trial: path3d, clearance, modes, joint_speeds.
* `plots_bench`   -- many trials: success_rates, path_ratio, clearance per group.
* `plots_compare` -- several planners' clearances on one scenario (records handed in).

    plot_run("runs/seed0", "plots/")        # path3d, clearance, modes, joint_speeds (.png + .svg)
    plot_bench("bench-out", "plots/")       # success_rates, path_ratio, clearance
    plot_path("runs/seed0", "plots/")       # either, by what the folder holds
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..core.errors import InputError
from . import records
from .figures import FORMATS, figure_png_bytes, planner_color, save_figure
from .plots_bench import BENCH_FIGURES, bench_figures, plot_bench, success_table
from .plots_compare import figure_planner_clearances, plot_planner_clearances
from .plots_trial import TRIAL_FIGURES, plot_run, trial_figures

__all__ = ["BENCH_FIGURES", "FORMATS", "TRIAL_FIGURES", "bench_figures", "figure_planner_clearances",
           "figure_png_bytes", "planner_color", "plot_bench", "plot_path", "plot_planner_clearances", "plot_run",
           "save_figure", "success_table", "trial_figures"]


def plot_path(path: str | Path, out_dir: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """`armbug plot PATH`: the trial plots of a run folder, or the bench plots of a bench folder or
    a sweep's results store, into out_dir; the paths written."""
    if records.is_run_dir(path):
        record = records.as_record(path)
        if record.trajectory.dim == 2:
            from .plots_plane import plot_plane_run

            return plot_plane_run(record, out_dir, formats)
        return plot_run(path, out_dir, formats)
    if records.is_bench_dir(path) or records.is_store_file(path) or Path(path).suffix == ".csv":
        return plot_bench(path, out_dir, formats)
    raise InputError("path", f"{path} is neither an `armbug run --out` folder (scenario.json, trajectory.npz, "
                             "result.json), an `armbug bench --out` folder (results.csv) nor a results store")
