"""The one summary of many trials, shared by `armbug bench` (its table, summary.json) and
`armbug report` (per-group tables of a store): rows are grouped by their whole configuration
(every option but the seed), and each group gets one entry with every statistic both views show.

Statistics: trial and status counts, success rate with a 95% Wilson interval, minimum EE and
arm clearances [m], path-ratio median / p90 / worst, time median [s], time-ratio median, peak
joint-speed ratio, joint-limit margin [rad], stalls [s], mode-switch median / p90; and the
effort (core.metrics.effort_metrics): medians of every effort integral, the peak torque ratio
and the worst tracking error.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ..core.config import STATUSES, TrialConfig, scalar_options

Z_95 = 1.959963984540054
"""Two-sided 95% normal quantile."""
GROUP_BY: tuple[str, ...] = (*(name for name, _ in scalar_options()), "suite", "params")
"""A group is one configuration: every scalar option, the suite and the parameter tables."""
SHOWN = ("planner", "controller", "sim", "suite", "noise", "params")
"""Group columns with a table column of their own; any other option that differs from its default
is folded into the params label."""
ALL_STATUSES = (*STATUSES, "error")


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion, as fractions in [0, 1]."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)     # exact at the ends, no rounding
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def quantile(values: Sequence[float], q: float) -> float | None:
    """The q-quantile (linear interpolation), None for no values."""
    return float(np.quantile(values, q)) if len(values) else None


def param_label(group: dict[str, Any]) -> str:
    """'name=value, ...' of the group's planner and controller parameters alone; '-' for none."""
    raw = group.get("params")
    data = json.loads(raw) if isinstance(raw, str) and raw else (raw or {})
    parts = [f"{k}={v}" for owner in ("planner", "controller") for k, v in sorted((data.get(owner) or {}).items())]
    return ", ".join(parts) or "-"


def params_label(group: dict[str, Any]) -> str:
    """'name=value, ...' of the group's parameters and of options not shown in their own column
    that differ from the default; '-' for none."""
    raw = group.get("params")
    data = json.loads(raw) if isinstance(raw, str) and raw else (raw or {})
    parts = [f"{k}={v}" for owner in ("planner", "controller") for k, v in sorted((data.get(owner) or {}).items())]
    defaults = TrialConfig()
    for name in GROUP_BY:
        value = group.get(name)
        if name not in SHOWN and value is not None and value != getattr(defaults, name, None):
            parts.append(f"{name}={value:g}" if isinstance(value, float) else f"{name}={value}")
    return ", ".join(parts) or "-"


def _values(rows: list[dict[str, Any]], column: str, reached_only: bool = False) -> list[float]:
    return [float(r[column]) for r in rows if r.get(column) is not None
            and not (isinstance(r[column], float) and math.isnan(r[column]))
            and (not reached_only or r["status"] == "reached")]


def _extreme(values: list[float], fn: Any) -> float | None:
    return fn(values) if values else None


def summarize_group(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Every statistic of one group's rows (see the module docstring)."""
    n = len(rows)
    reached = sum(r["status"] == "reached" for r in rows)
    ratios = _values(rows, "path_ratio", reached_only=True)
    times = _values(rows, "time", reached_only=True)
    switches = _values(rows, "mode_switches")
    stalls = _values(rows, "longest_stall")
    entry: dict[str, Any] = {"trials": n, "n": n, **{s: sum(r["status"] == s for r in rows) for s in ALL_STATUSES}}
    entry.update({
        "rate": reached / n if n else 0.0, "rate_ci": wilson_interval(reached, n),
        "min_clearance_ee": _extreme(_values(rows, "min_clearance_ee"), min),
        "min_clearance_arm": _extreme(_values(rows, "min_clearance_arm"), min),
        "min_clearance_body": _extreme(_values(rows, "min_clearance_body"), min),
        "median_path_ratio": quantile(ratios, 0.5), "path_ratio_p50": quantile(ratios, 0.5),
        "path_ratio_p90": quantile(ratios, 0.9), "worst_path_ratio": _extreme(ratios, max),
        "median_time": quantile(times, 0.5), "time_p50": quantile(times, 0.5),
        "median_time_ratio": quantile(_values(rows, "time_ratio", reached_only=True), 0.5),
        "max_joint_speed_ratio": _extreme(_values(rows, "max_joint_speed_ratio"), max),
        "min_joint_limit_margin": _extreme(_values(rows, "min_joint_limit_margin"), min),
        "median_longest_stall": quantile(stalls, 0.5), "max_longest_stall": _extreme(stalls, max),
        "mode_switches_p50": quantile(switches, 0.5), "mode_switches_p90": quantile(switches, 0.9),
    })
    entry.update({f"median_{name}": quantile(_values(rows, name), 0.5) for name in EFFORT_MEDIANS})
    entry["max_torque_ratio"] = _extreme(_values(rows, "max_torque_ratio"), max)
    entry["max_tracking_error"] = _extreme(_values(rows, "tracking_error"), max)
    return entry


EFFORT_MEDIANS = ("effort_torque", "effort_dynamic", "energy", "effort_accel", "jerk_ee")
"""The effort integrals whose median over a group's trials the summary gives."""
EFFORT_HEADER = ("planner", "suite", "params", "effort_torque [N²m²s]", "effort_dynamic [N²m²s]", "energy [J]",
                 "effort_accel [rad²/s³]", "jerk_ee [m²/s⁵]", "peak τ/limit", "max tracking error [m]")
"""The effort table: medians of the integrals, the peak torque ratio, the worst tracking error."""


def effort_cells(groups: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """The effort table's cells (EFFORT_HEADER), one tuple per group that recorded torques."""
    return [(str(g["planner"]), str(g["suite"]), str(g.get("params") or "-"),
             *(_fmt(g.get(f"median_{name}"), ".4g") for name in EFFORT_MEDIANS),
             _fmt(g.get("max_torque_ratio"), ".3f"), _fmt(g.get("max_tracking_error"), ".2e"))
            for g in groups if g.get("median_effort_torque") is not None]


def flat_robot(metrics: dict[str, Any]) -> dict[str, Any]:
    """The metrics with result.json's `robot` object as flat columns: `robot_name` (the robot that
    ran, e.g. "iiwa" for a configured "auto"), `robot_urdf`, `robot_ee_link`, `robot_dof`."""
    robot = metrics.get("robot")
    out = {k: v for k, v in metrics.items() if k != "robot"}
    if isinstance(robot, dict):
        out["robot_name"] = robot.get("name")
        for part in ("urdf", "ee_link", "dof"):
            out[f"robot_{part}"] = robot.get(part)
    elif isinstance(robot, str):
        out["robot_name"] = robot
    return out


def with_metrics(row: dict[str, Any], metrics: dict[str, Any]) -> dict[str, Any]:
    """A trial's configuration `row` with its metrics (flat_robot) added; no metric overwrites a
    column the row already has, so a trial that errored (no metrics) groups with its configuration."""
    out = dict(row)
    for name, value in flat_robot(metrics).items():
        out.setdefault(name, value)
    return out


def _named_robot(row: dict[str, Any]) -> dict[str, Any]:
    """A row whose `robot` is result.json's object (rows built from a result's metrics): its name
    in `robot`, the rest as flat_robot's columns."""
    if not isinstance(row.get("robot"), dict):
        return row
    flat = flat_robot(row)
    flat["robot"] = flat["robot_name"]
    return flat


def group_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary per configuration (GROUP_BY), in first-seen order; `params` becomes its label."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for raw in rows:
        row = _named_robot(raw)
        groups.setdefault(tuple(row.get(k) for k in GROUP_BY), []).append(row)
    out = []
    for key, members in groups.items():
        entry = dict(zip(GROUP_BY, key))
        entry["param_label"] = param_label(entry)
        entry["params"] = params_label(entry)
        ran = {m["robot_name"] for m in members if m.get("robot_name")}
        if len(ran) == 1:
            entry["robot"] = ran.pop()  # the robot that ran ("auto" resolved), as tables show it
        entry.update(summarize_group(members))
        out.append(entry)
    return out


def _fmt(value: Any, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return format(value, spec)


BENCH_HEADER = ("planner", "suite", "reached", "deadlock", "timeout", "collision", "min EE clr [m]",
                "min arm clr [m]", "median path ratio", "worst path ratio", "median time [s]",
                "median time / min time", "peak qd / limit")
REPORT_HEADER = ("planner", "controller", "sim", "suite", "noise [m]", "params", "n", "reached [%] (95% CI)",
                 "collision", "deadlock", "timeout", "error", "min EE clr [m]", "min arm clr [m]",
                 "path ratio p50", "path ratio p90", "time p50 [s]", "mode switches p50", "mode switches p90")


def bench_cells(groups: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """The bench table's cells (BENCH_HEADER), one tuple per group."""
    return [(str(g["planner"]), str(g["suite"]), f"{g['reached']}/{g['trials']}", str(g["deadlock"]),
             str(g["timeout"]), str(g["collision"]), _fmt(g["min_clearance_ee"], ".3f"),
             _fmt(g["min_clearance_arm"], ".3f"), _fmt(g["median_path_ratio"], ".3f"),
             _fmt(g["worst_path_ratio"], ".3f"), _fmt(g["median_time"], ".2f"),
             _fmt(g["median_time_ratio"], ".2f"), _fmt(g["max_joint_speed_ratio"], ".3f")) for g in groups]


def report_cells(groups: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """The report table's cells (REPORT_HEADER), one tuple per group."""
    cells: list[tuple[str, ...]] = []
    for g in groups:
        lo, hi = g["rate_ci"]
        noise = "-" if g.get("noise") is None else f"{g['noise']:g}"
        cells.append((str(g["planner"]), str(g.get("controller") or "-"), str(g.get("sim")), str(g["suite"]), noise,
                      str(g.get("params") or "-"), str(g["n"]),
                      f"{100 * g['rate']:.1f} ({100 * lo:.1f}-{100 * hi:.1f})",
                      str(g["collision"]), str(g["deadlock"]), str(g["timeout"]), str(g["error"]),
                      _fmt(g["min_clearance_ee"], ".3f"), _fmt(g["min_clearance_arm"], ".3f"),
                      _fmt(g["path_ratio_p50"], ".3f"), _fmt(g["path_ratio_p90"], ".3f"),
                      _fmt(g["time_p50"], ".2f"), _fmt(g["mode_switches_p50"], "g"),
                      _fmt(g["mode_switches_p90"], "g")))
    return cells


def _md_cell(text: str) -> str:
    """A Markdown table cell: HTML and pipes escaped, newlines as spaces (a name cannot inject markup)."""
    escaped = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace("|", "\\|")
    return " ".join(escaped.split("\n")).replace("\r", " ")


def markdown(header: Sequence[str], cells: Iterable[Sequence[str]]) -> str:
    """A Markdown table (one trailing newline); every cell escaped."""
    lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in cells]
    return "\n".join(lines) + "\n"
