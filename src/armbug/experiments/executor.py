"""Run trials through a `concurrent.futures.Executor`: the one execution path of sweep and bench.

A local process pool by default; with a scheduler address, a Dask cluster through its
executor API (`distributed.Client.get_executor`). Each job is the spec's compact payload (plain
dicts). A trial that raises is a result with status `error` and its message; a worker process
that dies breaks the local pool: the trials that were in flight are re-run one at a time in a
fresh process, so the one that kills its worker again is an `error` and the others are not lost.
"""

from __future__ import annotations

import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..core.config import TrialSpec
from ..core.errors import InputError
from ..core.validate import write_atomic

MAX_ATTEMPTS = 2
"""A trial whose worker dies (or whose task the cluster loses) is tried this many times."""
IN_FLIGHT_PER_WORKER = 2
"""Trials submitted ahead per worker: enough to keep workers busy, few to re-run on a crash."""
DEFAULT_TRIAL_TIMEOUT_S = 300.0
"""Wall-clock budget of one trial [s] before it is stored as an error."""

TrialFunction = Callable[[TrialSpec], tuple[str, dict[str, Any], Any]]
"""spec -> (status, metrics, trajectory or None)."""
ResultSink = Callable[[TrialSpec, dict[str, Any], int], None]
"""(spec, result row {status, metrics, error, wall_time [s]}, attempts) -> None."""


class TrialTimeoutError(Exception):
    """The trial ran past its wall-clock budget."""


def run_armbug_trial(spec: TrialSpec) -> tuple[str, dict[str, Any], Any]:
    """The real trial: (status, metrics, trajectory). Imports the simulation layer on first use."""
    from ..core.scenario import make_scenario
    from ..trial import run_trial_config

    result = run_trial_config(make_scenario(spec.suite, spec.seed), spec.config)
    return result.status, result.metrics, result.trajectory


@contextmanager
def _wall_clock_limit(seconds: float) -> Iterator[None]:
    """SIGALRM after `seconds` [s] in a worker's main thread (elsewhere, e.g. a Dask thread: none)."""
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


def execute_payload(payload: dict[str, Any], timeout_s: float, trajectory_dir: str | None,
                    trial_fn: TrialFunction = run_armbug_trial) -> dict[str, Any]:
    """Run one trial in a worker from its payload (TrialSpec.to_payload); never raises for the
    trial's own failures. The trajectory, if asked for, goes to trajectory_dir/<key>.npz."""
    start = time.perf_counter()
    try:
        spec = TrialSpec.from_payload(payload)
        with _wall_clock_limit(timeout_s):
            status, metrics, trajectory = trial_fn(spec)
        if trajectory_dir is not None and trajectory is not None:
            write_atomic(Path(trajectory_dir) / f"{spec.key}.npz", trajectory.save_npz, "trajectory")
        return {"status": status, "metrics": metrics, "error": None, "wall_time": time.perf_counter() - start}
    except Exception as exc:  # noqa: BLE001 - a failing trial is a result, not a crash of the experiment
        return {"status": "error", "metrics": {}, "error": f"{type(exc).__name__}: {exc}",
                "wall_time": time.perf_counter() - start}


class Workers:
    """The executor in use; a broken local pool can be replaced (a Dask cluster recovers itself)."""

    def __init__(self, workers: int, scheduler: str | None) -> None:
        self.count = workers
        self._client: Any = None
        self.renewable = scheduler is None
        if scheduler is None:
            self.executor: Executor = ProcessPoolExecutor(max_workers=workers)
            return
        self._client = _dask_client(scheduler)
        self.executor = self._client.get_executor()

    def renew(self) -> None:
        """Shut the broken local pool down and start a fresh one."""
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.executor = ProcessPoolExecutor(max_workers=self.count)

    def close(self) -> None:
        """Stop the pool (and disconnect from the cluster)."""
        if self._client is not None:
            self.executor.shutdown(wait=False)          # Dask's executor has no cancel_futures
            self._client.close()
        else:
            self.executor.shutdown(wait=False, cancel_futures=True)


def _dask_client(scheduler: str) -> Any:
    """A Dask client of the cluster at tcp://HOST:PORT, or InputError."""
    if not scheduler.startswith("tcp://"):
        raise InputError("--scheduler", f"must be tcp://HOST:PORT, got {scheduler!r}")
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler", "needs Dask: pip install 'armbug[dask]'") from None
    try:
        return Client(scheduler, timeout="10s")  # type: ignore[no-untyped-call, unused-ignore]
    except (OSError, TimeoutError) as exc:
        raise InputError("--scheduler", f"cannot reach {scheduler}: {exc}") from None


class _Run:
    """One execution: the queue, the futures in flight, and where results go."""

    def __init__(self, pool: Workers, timeout_s: float, traj_dir: str | None, trial_fn: TrialFunction,
                 sink: ResultSink) -> None:
        self.pool, self.timeout_s, self.traj_dir, self.trial_fn, self.sink = pool, timeout_s, traj_dir, trial_fn, sink
        self.queue: deque[tuple[TrialSpec, int]] = deque()
        self.pending: dict[Future[dict[str, Any]], tuple[TrialSpec, int]] = {}

    def _args(self, spec: TrialSpec) -> tuple[Any, ...]:
        return (execute_payload, spec.to_payload(), self.timeout_s, self.traj_dir, self.trial_fn)

    def died(self, spec: TrialSpec, attempts: int, why: str) -> None:
        """Record a trial whose worker was lost as an error."""
        self.sink(spec, {"status": "error", "metrics": {}, "error": why, "wall_time": 0.0}, attempts)

    def fill(self) -> bool:
        """Submit queued trials up to the in-flight limit; False if the pool turned out broken."""
        while self.queue and len(self.pending) < self.pool.count * IN_FLIGHT_PER_WORKER:
            spec, attempt = self.queue.popleft()
            try:
                future = self.pool.executor.submit(*self._args(spec))
            except BrokenProcessPool:                   # a worker died since the last check
                self.queue.appendleft((spec, attempt))
                return False
            self.pending[future] = (spec, attempt)
        return True

    def collect(self) -> list[tuple[TrialSpec, int]]:
        """Wait for at least one result and record what finished; the suspects of a broken pool."""
        done, _ = wait(self.pending, return_when=FIRST_COMPLETED) if self.pending else (set(), set())
        suspects: list[tuple[TrialSpec, int]] = []
        for future in done:
            spec, attempt = self.pending.pop(future)
            try:
                self.sink(spec, future.result(), attempt)
            except BrokenProcessPool:
                suspects.append((spec, attempt))
            except Exception as exc:  # noqa: BLE001 - e.g. Dask's KilledWorker
                if attempt < MAX_ATTEMPTS:
                    self.queue.appendleft((spec, attempt + 1))
                else:
                    self.died(spec, attempt, f"{type(exc).__name__}: {exc}")
        return suspects

    def recover(self, suspects: list[tuple[TrialSpec, int]]) -> None:
        """The pool is broken: every trial still in it is a suspect. Re-run each alone."""
        suspects += list(self.pending.values())
        self.pending.clear()
        self.pool.renew()
        for spec, attempt in suspects:
            with ProcessPoolExecutor(max_workers=1) as solo:
                try:
                    self.sink(spec, solo.submit(*self._args(spec)).result(), attempt + 1)
                except BrokenProcessPool:
                    self.died(spec, attempt + 1, f"worker process died running this trial ({attempt + 1} attempts)")


def execute_specs(specs: list[TrialSpec], sink: ResultSink, workers: int, scheduler: str | None = None,
                  timeout_s: float = DEFAULT_TRIAL_TIMEOUT_S, trajectory_dir: str | Path | None = None,
                  trial_fn: TrialFunction = run_armbug_trial) -> None:
    """Run every spec on `workers` processes (or the Dask cluster at `scheduler`), handing each
    result to `sink` as it arrives; `timeout_s` [s] is each trial's wall-clock budget."""
    pool = Workers(workers, scheduler)
    traj_dir = None if trajectory_dir is None else str(trajectory_dir)
    run = _Run(pool, timeout_s, traj_dir, trial_fn, sink)
    run.queue.extend((s, 1) for s in specs)
    try:
        while run.queue or run.pending:
            healthy = run.fill()
            suspects = run.collect()
            if (suspects or not healthy) and pool.renewable:
                run.recover(suspects)
    finally:
        pool.close()
