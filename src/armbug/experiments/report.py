"""`armbug report STORE`: the per-configuration table of a results store, printed and as Markdown.

The statistics are experiments.summary's (shared with `armbug bench`)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from .summary import GROUP_BY, REPORT_HEADER, Z_95, group_rows, markdown, quantile, report_cells, wilson_interval

__all__ = ["GROUP_BY", "REPORT_HEADER", "Z_95", "group_rows", "markdown_report", "quantile", "report_cells",
           "wilson_interval"]


def markdown_report(groups: list[dict[str, Any]]) -> str:
    """The report table as Markdown."""
    return markdown(REPORT_HEADER, report_cells(groups))


def report_markdown_of_rows(rows: Iterable[dict[str, Any]]) -> str:
    """Group store rows and render the report table as Markdown."""
    return markdown_report(group_rows(rows))
