"""Progress bar and result table on the terminal (rich)."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any

from .bench import TABLE_HEADER, table_rows

TABLE_WIDTH = 200
"""Characters: the table is printed whole even when stdout is not a terminal."""


class TrialProgress:
    """A rich progress bar on stderr: done/total, failures, trials per second, ETA.

    `failure_label` names what counts as a failure ("not reached", "errors"); disabled, it
    only counts."""

    def __init__(self, label: str, total: int, failure_label: str, enabled: bool = True) -> None:
        self.failed = 0
        self._bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(),
                             TextColumn(f"{{task.fields[failed]}} {failure_label}"),
                             TextColumn("{task.fields[rate]} trials/s"), TimeElapsedColumn(),
                             TimeRemainingColumn(), console=Console(file=sys.stderr))
        self._bar.start()
        self._task = self._bar.add_task(label, total=total, failed=0, rate="-")

    def advance(self, failed: bool) -> None:
        self.failed += failed
        if self._bar is None:
            return
        task = self._bar.tasks[0]
        elapsed = task.elapsed or 0.0
        rate = f"{(task.completed + 1) / elapsed:.1f}" if elapsed else "-"
        self._bar.update(self._task, advance=1, failed=self.failed, rate=rate)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


def progress_rows(rows: Iterable[dict[str, Any]], total: int) -> Iterator[dict[str, Any]]:
    """Pass bench rows through while a progress bar runs (failure: not reached)."""
    bar = TrialProgress("trials", total, "not reached")
    try:
        for row in rows:
            bar.advance(row["status"] != "reached")
            yield row
    finally:
        bar.close()


def print_table(summary: list[dict[str, Any]]) -> None:
    """The benchmark table on stdout."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="armbug bench")
    for name in TABLE_HEADER:
        text_column = name in ("planner", "suite")
        table.add_column(escape(name), justify="left" if text_column else "right", no_wrap=text_column)
    for row in table_rows(summary):
        table.add_row(*row)
    Console(width=max(TABLE_WIDTH, Console().width)).print(table)
