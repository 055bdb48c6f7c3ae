"""Run a sweep's trials into a results store (resumable), through experiments.executor.

One writer (this process) stores each result as it arrives. Finished keys are skipped, so a
killed sweep resumes.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.config import TrialSpec
from .executor import (
    DEFAULT_TRIAL_TIMEOUT_S,
    TrialFunction,
    TrialTimeoutError,
    effective_workers,
    execute_payload,
    execute_specs,
    run_armbug_trial,
)
from .progress import TrialProgress
from .store import ResultsStore

__all__ = ["SweepSummary", "TrialTimeoutError", "execute_payload", "run_armbug_trial", "run_sweep"]


@dataclass
class SweepSummary:
    """Counts of one sweep run; `wall_time_s` in [s]."""

    total: int
    skipped: int
    ran: int
    errors: int
    reached: int
    wall_time_s: float
    retried: int = 0
    workers: int = 0

    def line(self, store_path: Path) -> str:
        """One line for the terminal: what ran, how fast, on how many workers, and where it went."""
        if self.ran == 0:
            return f"sweep: nothing to run: {self.total} trials already in the store {store_path}"
        rate = self.ran / self.wall_time_s if self.wall_time_s > 0 else 0.0
        retried = f", {self.retried} of them retried after an error" if self.retried else ""
        workers = f" on {self.workers} workers" if self.workers else ""
        return (f"sweep: {self.total} trials ({self.skipped} already in the store, {self.ran} run{retried}): "
                f"{self.reached} reached, {self.errors} errors, {self.wall_time_s:.1f} s{workers}, "
                f"{rate:.1f} trials/s -> {store_path}")


class StoreSink:
    """Writes each result into the store as it arrives, counting errors and reached trials."""

    def __init__(self, store: ResultsStore, bar: TrialProgress) -> None:
        self.store, self.bar = store, bar
        self.errors = 0
        self.reached = 0

    def __call__(self, spec: TrialSpec, row: dict[str, Any], attempts: int) -> None:
        self.store.write(spec, row["status"], row["metrics"], row["wall_time"], row["error"], attempts)
        self.errors += row["status"] == "error"
        self.reached += row["status"] == "reached"
        self.bar.advance(row["status"] == "error")


def run_sweep(specs: list[TrialSpec], store: ResultsStore, workers: int | None = None,
              scheduler: str | None = None, timeout_s: float = DEFAULT_TRIAL_TIMEOUT_S,
              save_trajectories: bool = False, trial_fn: TrialFunction = run_armbug_trial,
              progress: bool = True, retry_errors: bool = True) -> SweepSummary:
    """Run every spec not yet in `store` (`retry_errors`: and those stored as `error`, e.g. by an
    environment fault since fixed); results are written as they arrive (the longest expected
    trials are handed out first: experiments.schedule). `timeout_s` [s]."""
    start = time.perf_counter()
    finished = store.finished_keys(retry_errors=retry_errors)
    todo = [s for s in specs if s.key not in finished]
    errors_before = store.error_keys() if retry_errors else set()
    retried = sum(s.key in errors_before for s in todo)
    count = effective_workers(workers, len(todo)) if scheduler is None else (workers or os.cpu_count() or 1)
    bar = TrialProgress("sweep", len(todo), "errors", progress)
    sink = StoreSink(store, bar)
    try:
        if todo:
            execute_specs(todo, sink, count, scheduler, timeout_s,
                          store.trajectory_dir if save_trajectories else None, trial_fn, longest_first=True)
    finally:
        bar.close()
    return SweepSummary(total=len(specs), skipped=len(specs) - len(todo), ran=len(todo), errors=sink.errors,
                        reached=sink.reached, wall_time_s=time.perf_counter() - start, retried=retried,
                        workers=count if todo and scheduler is None else 0)
