"""`armbug report STORE`: per-group tables (success rate with a 95% Wilson interval,
clearances, path-ratio quantiles, time, mode switches), printed and as Markdown."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any

import numpy as np

Z_95 = 1.959963984540054
"""Two-sided 95% normal quantile."""
GROUP_BY = ("planner", "controller", "sim", "suite", "noise", "params")
REPORT_HEADER = ("planner", "controller", "sim", "suite", "noise [m]", "params", "n", "reached [%] (95% CI)",
                 "collision", "deadlock", "timeout", "error", "min EE clr [m]", "min arm clr [m]",
                 "path ratio p50", "path ratio p90", "time p50 [s]", "mode switches p50", "mode switches p90")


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


def quantile(values: list[float], q: float) -> float | None:
    """The q-quantile (linear interpolation), None for no values."""
    return float(np.quantile(values, q)) if values else None


def _params_label(params: Any) -> str:
    data = json.loads(params) if isinstance(params, str) else params
    parts = [f"{k}={v}" for owner in ("planner", "controller") for k, v in sorted(data.get(owner, {}).items())]
    return ", ".join(parts) or "-"


def group_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary per group (GROUP_BY), in first-seen order."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row.get(k) for k in GROUP_BY), []).append(row)
    out = []
    for key, rs in groups.items():
        n = len(rs)
        reached = [r for r in rs if r["status"] == "reached"]
        lo, hi = wilson_interval(len(reached), n)
        ratios = sorted(r["path_ratio"] for r in reached if r.get("path_ratio") is not None)
        times = [r["time"] for r in reached if r.get("time") is not None]
        switches = [float(r["mode_switches"]) for r in rs if r.get("mode_switches") is not None]
        ee = [r["min_clearance_ee"] for r in rs if r.get("min_clearance_ee") is not None]
        arm = [r["min_clearance_arm"] for r in rs if r.get("min_clearance_arm") is not None]
        entry = dict(zip(GROUP_BY, key))
        entry["params"] = _params_label(entry["params"])
        entry.update({
            "n": n, "reached": len(reached), "rate": len(reached) / n, "rate_ci": (lo, hi),
            **{s: sum(r["status"] == s for r in rs) for s in ("collision", "deadlock", "timeout", "error")},
            "min_clearance_ee": min(ee) if ee else None, "min_clearance_arm": min(arm) if arm else None,
            "path_ratio_p50": quantile(ratios, 0.5), "path_ratio_p90": quantile(ratios, 0.9),
            "time_p50": quantile(times, 0.5),
            "mode_switches_p50": quantile(switches, 0.5), "mode_switches_p90": quantile(switches, 0.9),
        })
        out.append(entry)
    return out


def _fmt(value: Any, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def report_cells(groups: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    cells = []
    for g in groups:
        lo, hi = g["rate_ci"]
        cells.append((g["planner"], g["controller"] or "-", g["sim"], g["suite"], f"{g['noise']:g}", g["params"],
                      str(g["n"]), f"{100 * g['rate']:.1f} ({100 * lo:.1f}-{100 * hi:.1f})",
                      str(g["collision"]), str(g["deadlock"]), str(g["timeout"]), str(g["error"]),
                      _fmt(g["min_clearance_ee"], ".3f"), _fmt(g["min_clearance_arm"], ".3f"),
                      _fmt(g["path_ratio_p50"], ".3f"), _fmt(g["path_ratio_p90"], ".3f"),
                      _fmt(g["time_p50"], ".2f"), _fmt(g["mode_switches_p50"], "g"),
                      _fmt(g["mode_switches_p90"], "g")))
    return cells


def markdown_report(groups: list[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(REPORT_HEADER) + " |", "|" + "---|" * len(REPORT_HEADER)]
    lines += ["| " + " | ".join(c) + " |" for c in report_cells(groups)]
    return "\n".join(lines) + "\n"
