"""One self-contained HTML page for a bench or a sweep store: its tables, its plots and interactive 3-D replays.

Offline by construction: the plots are embedded as base64 PNG (`data:` URIs), plotly.js is
inlined once in the page's head (from the installed plotly package), and nothing references
the network. Open the file in any browser, no server needed.

    write_html_report("bench-out", "report.html", replay_results=["run-out"])   # records, never new trials
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..core.validate import write_text_atomic
from ..core.version import __version__
from ..experiments.summary import (
    BENCH_HEADER,
    EFFORT_HEADER,
    REPORT_HEADER,
    bench_cells,
    effort_cells,
    group_rows,
    report_cells,
)
from .records import BenchData, BenchLike, TrialLike, as_record, load_bench

PAGE_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1200px;
       color: #222; padding: 0 1em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #f0f0f0; } td:first-child, td:nth-child(2), th:first-child { text-align: left; }
img.plot { max-width: 100%; border: 1px solid #eee; margin: 0.5em 0; }
.meta { color: #555; font-size: 0.9em; } .replay { border: 1px solid #ddd; margin: 1em 0; padding: 0.5em; }
code { background: #f6f6f6; padding: 0 0.2em; } div.wide { overflow-x: auto; }
"""
SUCCESS_HEADER = ("group", "reached", "rate", "95 % Wilson interval")
TRIAL_METRICS = (("status", "status", "{}"), ("time", "time [s]", "{:.2f}"), ("path_ratio", "path ratio", "{:.3f}"),
                 ("min_clearance_ee", "min EE clr [m]", "{:.3f}"), ("min_clearance_arm", "min arm clr [m]", "{:.3f}"),
                 ("mode_switches", "mode switches", "{}"), ("max_joint_speed_ratio", "peak qd / limit", "{:.3f}"),
                 ("effort_dynamic", "effort_dynamic [N²m²s]", "{:.4g}"), ("jerk_ee", "jerk_ee [m²/s⁵]", "{:.4g}"),
                 ("max_torque_ratio", "peak τ/limit", "{:.3f}"))


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def html_table(header: Sequence[str], rows: Iterable[Sequence[Any]], css_class: str = "") -> str:
    """A plain HTML table (cells escaped)."""
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in row) + "</tr>" for row in rows)
    cls = f' class="{_esc(css_class)}"' if css_class else ""
    return f"<div class='wide'><table{cls}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"


def bench_summary_table(data: BenchData) -> str:
    """The terminal table, from experiments.summary: `armbug bench`'s cells for a bench folder,
    `armbug report`'s for a sweep store."""
    groups = group_rows(data.rows)
    if data.is_store:
        return html_table(REPORT_HEADER, report_cells(groups), "summary")
    return html_table(BENCH_HEADER, bench_cells(groups), "summary")


def effort_table(data: BenchData) -> str:
    """The effort table of experiments.summary ("" when no trial recorded torques)."""
    cells = effort_cells(group_rows(data.rows))
    return "<h3>Effort</h3>" + html_table(EFFORT_HEADER, cells, "effort") if cells else ""


def success_rate_table(data: BenchData) -> str:
    from .plots import success_table

    rows = [(e["label"], f"{e['reached']}/{e['trials']}", f"{e['rate']:.2f}",
             f"{e['ci_low']:.2f} - {e['ci_high']:.2f}") for e in success_table(data)]
    return html_table(SUCCESS_HEADER, rows, "success")


def png_img_tag(png: bytes, alt: str) -> str:
    """An <img> with the PNG inline as a data: URI."""
    return f'<img class="plot" alt="{_esc(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">'


def _trial_metrics_table(record: Any) -> str:
    cells = []
    for key, _, fmt in TRIAL_METRICS:
        value = record.status if key == "status" else record.metrics.get(key)
        is_nan = isinstance(value, float) and math.isnan(value)
        cells.append("n/a" if value is None or is_nan else fmt.format(value))
    return html_table([label for _, label, _ in TRIAL_METRICS], [cells], "trial")


def _plotly_js() -> str:
    from plotly.offline import get_plotlyjs  # type: ignore[import-untyped, unused-ignore]

    return str(get_plotlyjs())


def replay_html(trials: Sequence[TrialLike], div_prefix: str = "replay") -> list[str]:
    """One <div> per trial holding its plotly replay (plotly.js not included)."""
    from .replay import replay_figure

    out = []
    for k, trial in enumerate(trials):
        record = as_record(trial)
        fig = replay_figure(record)
        div = fig.to_html(full_html=False, include_plotlyjs=False, div_id=f"{div_prefix}-{k}", auto_play=False,
                          config={"displaylogo": False, "responsive": True})
        out.append(f'<div class="replay"><h3>{_esc(record.label)}</h3>{_trial_metrics_table(record)}{div}</div>')
    return out


def write_html_report(bench: BenchLike | None, out_html: str | Path,
                      replay_results: Sequence[TrialLike] = (), title: str | None = None,
                      extra_figures: Mapping[str, Any] | None = None, plots: bool = True) -> Path:
    """Write one offline HTML page to `out_html`: the bench tables (summary as in the terminal,
    success rates with Wilson 95 % intervals), the bench plots (plots.BENCH_FIGURES) and
    `extra_figures` (name -> matplotlib Figure) as inline PNG, and an interactive 3-D replay of
    each of `replay_results` (TrialResult, TrialRecord or run folder). `bench` is an
    `armbug bench --out` folder, a sweep's results store (SQLite file), rows, or None for a page
    of replays only. Returns the path."""
    from .plots import bench_figures, figure_png_bytes

    parts: list[str] = []
    page_title = title or "armbug report"
    if bench is not None:
        data = load_bench(bench)
        kind = "Sweep store" if data.is_store else "Bench"
        source = f" <code>{_esc(data.source)}</code>" if data.source else ""
        meta = ", ".join(f"{_esc(k)} = {_esc(v)}" for k, v in data.meta.items()
                         if k in ("sim", "controller", "noise", "trials_per_suite", "workers", "cpu_count"))
        parts.append(f"<h2>{kind}{source}</h2><p class='meta'>{len(data.rows)} trials. {meta}</p>")
        parts.append(bench_summary_table(data))
        parts.append(effort_table(data))
        parts.append("<h3>Success rates</h3>" + success_rate_table(data))
        if plots:
            parts.append("<h2>Plots</h2>")
            parts += [png_img_tag(figure_png_bytes(fig), name) for name, fig in bench_figures(data).items()]
    for name, fig in (extra_figures or {}).items():
        parts.append(f"<h3>{_esc(name)}</h3>" + png_img_tag(figure_png_bytes(fig), name))
    replays = replay_html(list(replay_results))
    if replays:
        parts.append("<h2>3-D replays</h2><p class='meta'>Drag to rotate, scroll to zoom; the slider scrubs "
                     "through time, play animates from the start. Arm: base and link frames 0-6.</p>")
        parts += replays
    head_js = f'<script type="text/javascript">{_plotly_js()}</script>' if replays else ""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    page = (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>{_esc(page_title)}</title>"
            f"<style>{PAGE_CSS}</style>{head_js}</head><body><h1>{_esc(page_title)}</h1>"
            f"<p class='meta'>armbug {_esc(__version__)}, written {stamp}.</p>{''.join(parts)}</body></html>\n")
    return write_text_atomic(out_html, page, "--html")
