"""The progress bar on the terminal (rich)."""

from __future__ import annotations

import sys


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
        """One more trial done (`failed`: it counts as a failure)."""
        self.failed += failed
        if self._bar is None:
            return
        task = self._bar.tasks[0]
        elapsed = task.elapsed or 0.0
        rate = f"{(task.completed + 1) / elapsed:.1f}" if elapsed else "-"
        self._bar.update(self._task, advance=1, failed=self.failed, rate=rate)

    def close(self) -> None:
        """Stop the bar."""
        if self._bar is not None:
            self._bar.stop()
