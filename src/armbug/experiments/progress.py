"""Progress bar and result table on the terminal (rich)."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any

from .bench import TABLE_HEADER, table_rows

TABLE_WIDTH = 200
"""Characters: the table is printed whole even when stdout is not a terminal."""


def progress_rows(rows: Iterable[dict[str, Any]], total: int) -> Iterator[dict[str, Any]]:
    """Pass rows through while a progress bar (done/total, failures, rate, ETA) runs on stderr."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(file=sys.stderr)
    columns = (TextColumn("trials"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[failed]} not reached"),
               TextColumn("{task.fields[rate]} trials/s"), TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("bench", total=total, failed=0, rate="-")
        failed = 0
        for row in rows:
            failed += row["status"] != "reached"
            elapsed = bar.tasks[0].elapsed or 0.0
            done = bar.tasks[0].completed + 1
            bar.update(task, advance=1, failed=failed, rate=f"{done / elapsed:.1f}" if elapsed else "-")
            yield row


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
