"""Run a sweep's trials through a `concurrent.futures.Executor` into a results store.

A local process pool by default; with a scheduler address, a Dask cluster through its
executor API (`distributed.Client.get_executor`). One writer (this process) stores each
result as it arrives. A trial that raises is stored as `error` with its message; a worker
process that dies breaks the local pool: the trials that were in flight are re-run one at a
time in a fresh process, so the one that kills its worker again is stored as `error` and
the others are not lost. Finished keys are skipped, so a killed sweep resumes.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..core.scenario import make_scenario
from ..trial import run_trial_config
from .progress import TrialProgress
from .spec import TrialSpec
from .store import ResultsStore

MAX_ATTEMPTS = 2
"""A trial whose worker dies (or whose task the cluster loses) is tried this many times."""
IN_FLIGHT_PER_WORKER = 2
"""Trials submitted ahead per worker: enough to keep workers busy, few to re-run on a crash."""

TrialFunction = Callable[[TrialSpec], tuple[str, dict[str, Any], Any]]


class TrialTimeoutError(Exception):
    """The trial ran past its wall-clock budget."""


def run_armbug_trial(spec: TrialSpec) -> tuple[str, dict[str, Any], Any]:
    """The real trial: (status, metrics, trajectory)."""
    result = run_trial_config(make_scenario(spec.suite, spec.seed), spec.trial_config())
    return result.status, result.metrics, result.trajectory


@contextmanager
def _wall_clock_limit(seconds: float) -> Iterator[None]:
    """SIGALRM after `seconds` in a worker's main thread (elsewhere, e.g. a Dask thread: none)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def _expired(signum: int, frame: Any) -> None:
        raise TrialTimeoutError(f"wall-clock timeout after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def execute_spec(spec: TrialSpec, timeout_s: float, trajectory_dir: str | None,
                 trial_fn: TrialFunction = run_armbug_trial) -> dict[str, Any]:
    """Run one trial in a worker; never raises for the trial's own failures."""
    start = time.perf_counter()
    try:
        with _wall_clock_limit(timeout_s):
            status, metrics, trajectory = trial_fn(spec)
        if trajectory_dir is not None and trajectory is not None:
            folder = Path(trajectory_dir)
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{spec.key}.tmp.npz"
            trajectory.save_npz(tmp)
            tmp.replace(folder / f"{spec.key}.npz")
        return {"status": status, "metrics": metrics, "error": None, "wall_time": time.perf_counter() - start}
    except Exception as exc:  # noqa: BLE001 - a failing trial is a result, not a crash of the sweep
        return {"status": "error", "metrics": {}, "error": f"{type(exc).__name__}: {exc}",
                "wall_time": time.perf_counter() - start}


@dataclass
class SweepSummary:
    total: int
    skipped: int
    ran: int
    errors: int
    reached: int
    wall_time_s: float

    def line(self, store_path: Path) -> str:
        rate = self.ran / self.wall_time_s if self.wall_time_s > 0 else 0.0
        return (f"sweep: {self.total} trials ({self.skipped} already in the store, {self.ran} run): "
                f"{self.reached} reached, {self.errors} errors, {self.wall_time_s:.1f} s, "
                f"{rate:.1f} trials/s -> {store_path}")


class _Workers:
    """The executor in use; a broken local pool can be replaced (a Dask cluster recovers itself)."""

    def __init__(self, workers: int, scheduler: str | None) -> None:
        self._workers = workers
        self._client = None
        if scheduler is None:
            self.executor: Executor = ProcessPoolExecutor(max_workers=workers)
            self.renewable = True
            return
        if not scheduler.startswith("tcp://"):
            raise InputError("--scheduler", f"must be tcp://HOST:PORT, got {scheduler!r}")
        try:
            from distributed import Client
        except ImportError:
            raise InputError("--scheduler", "needs Dask: pip install 'armbug[dask]'") from None
        try:
            self._client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError("--scheduler", f"cannot reach {scheduler}: {exc}") from None
        self.executor = self._client.get_executor()
        self.renewable = False

    def renew(self) -> None:
        """Shut the broken local pool down and start a fresh one."""
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.executor = ProcessPoolExecutor(max_workers=self._workers)

    def close(self) -> None:
        if self._client is not None:
            self.executor.shutdown(wait=False)          # Dask's executor has no cancel_futures
            self._client.close()
        else:
            self.executor.shutdown(wait=False, cancel_futures=True)


def run_sweep(specs: list[TrialSpec], store: ResultsStore, workers: int | None = None,
              scheduler: str | None = None, timeout_s: float = 300.0, save_trajectories: bool = False,
              trial_fn: TrialFunction = run_armbug_trial, progress: bool = True) -> SweepSummary:
    """Run every spec not yet in `store`; results are written as they arrive."""
    start = time.perf_counter()
    workers = workers or os.cpu_count() or 1
    finished = store.finished_keys()
    todo = [s for s in specs if s.key not in finished]
    traj_dir = str(store.trajectory_dir) if save_trajectories else None
    bar = TrialProgress("sweep", len(todo), "errors", progress)
    counts = {"errors": 0, "reached": 0}

    def record(spec: TrialSpec, row: dict[str, Any], attempts: int) -> None:
        store.write(spec, row["status"], row["metrics"], row["wall_time"], row["error"], attempts)
        counts["errors"] += row["status"] == "error"
        counts["reached"] += row["status"] == "reached"
        bar.advance(row["status"] == "error")

    def died(spec: TrialSpec, attempts: int, why: str) -> None:
        record(spec, {"status": "error", "metrics": {}, "error": why, "wall_time": 0.0}, attempts)

    pool = _Workers(workers, scheduler)
    try:
        queue: deque[tuple[TrialSpec, int]] = deque((s, 1) for s in todo)
        pending: dict[Future, tuple[TrialSpec, int]] = {}
        while queue or pending:
            broken = False
            while queue and len(pending) < workers * IN_FLIGHT_PER_WORKER:
                spec, attempt = queue.popleft()
                try:
                    future = pool.executor.submit(execute_spec, spec, timeout_s, traj_dir, trial_fn)
                except BrokenProcessPool:                   # a worker died since the last check
                    queue.appendleft((spec, attempt))
                    broken = True
                    break
                pending[future] = (spec, attempt)
            done, _ = wait(pending, return_when=FIRST_COMPLETED) if pending else (set(), set())
            suspects: list[tuple[TrialSpec, int]] = []
            for future in done:
                spec, attempt = pending.pop(future)
                try:
                    record(spec, future.result(), attempt)
                except BrokenProcessPool:
                    suspects.append((spec, attempt))
                except Exception as exc:  # noqa: BLE001 - e.g. Dask's KilledWorker
                    if attempt < MAX_ATTEMPTS:
                        queue.appendleft((spec, attempt + 1))
                    else:
                        died(spec, attempt, f"{type(exc).__name__}: {exc}")
            if (suspects or broken) and pool.renewable:
                # The pool is broken: every trial still in it is a suspect. Re-run each alone.
                suspects += list(pending.values())
                pending.clear()
                pool.renew()
                for spec, attempt in suspects:
                    _run_alone(spec, attempt, timeout_s, traj_dir, trial_fn, record, died)
    finally:
        pool.close()
        bar.close()
    return SweepSummary(total=len(specs), skipped=len(specs) - len(todo), ran=len(todo), errors=counts["errors"],
                        reached=counts["reached"], wall_time_s=time.perf_counter() - start)


def _run_alone(spec: TrialSpec, attempt: int, timeout_s: float, traj_dir: str | None, trial_fn: TrialFunction,
               record: Callable[..., None], died: Callable[..., None]) -> None:
    """One suspect trial in a process of its own: a second death makes it an error."""
    with ProcessPoolExecutor(max_workers=1) as solo:
        try:
            record(spec, solo.submit(execute_spec, spec, timeout_s, traj_dir, trial_fn).result(), attempt + 1)
        except BrokenProcessPool:
            died(spec, attempt + 1, f"worker process died running this trial ({attempt + 1} attempts)")
