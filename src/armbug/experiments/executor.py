"""Run trials through a `concurrent.futures.Executor`: the one execution path of sweep and bench.

A local process pool by default; with a scheduler address, a Dask cluster through its
executor API (`distributed.Client.get_executor`). Each job is the spec's compact payload (plain
dicts). A trial that raises is a result with status `error` and its message; a worker process
that dies breaks the local pool: the trials that were in flight are re-run one at a time in a
fresh process, so the one that kills its worker again is an `error` and the others are not lost.

Stopping: when the run ends by an exception (Ctrl-C, SIGTERM turned into `Interrupted` by the CLI,
an internal error), results that already arrived are handed to the sink, then the local workers are
terminated and joined: none is left behind. Each local worker ignores SIGINT (the parent stops it)
and dies with its parent if that is killed outright (SIGKILL): PR_SET_PDEATHSIG on Linux, and a
watchdog thread polling os.getppid() everywhere. The wall-clock timeout is the same on both paths:
SIGALRM in a local worker's main thread, a watched trial thread in a Dask worker's thread.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

from ..core.config import TrialSpec
from ..core.errors import InputError
from ..core.validate import write_atomic
from . import schedule

MAX_ATTEMPTS = 2
"""A trial whose worker dies (or whose task the cluster loses) is tried this many times."""
IN_FLIGHT_PER_WORKER = 2
"""Trials submitted ahead per worker: enough to keep workers busy, few to re-run on a crash."""
DEFAULT_TRIAL_TIMEOUT_S = 300.0
"""Wall-clock budget of one trial [s] before it is stored as an error (at least WALL_S_PER_SIM_S
per simulated second of the trial's own limit, for the real trial)."""
WALL_S_PER_SIM_S = 10.0
"""A real trial's wall-clock budget is at least this many seconds per simulated second of its
time limit [s/s], so that a trial ends by its own time limit and the wall clock only catches a
hang: a 2-D limit is up to 6x the straight line's time (144 s for a 12 m task), and the dynamic
Husky, the costliest simulation per step, ran past the fixed 300 s on a loaded machine (the
costs per simulated second: docs/results/performance.md)."""


TrialFunction = Callable[[TrialSpec], tuple[str, dict[str, Any], Any]]
"""spec -> (status, metrics, trajectory or None)."""
ResultSink = Callable[[TrialSpec, dict[str, Any], int], None]
"""(spec, result row {status, metrics, error, wall_time [s]}, attempts) -> None."""


MAX_PORT = 65535
PORT_DIGITS = 5
SCHEDULER_CONNECT_S = 10.0
"""How long [s] the scheduler's port may take to accept a connection before the sweep is refused."""
PARENT_POLL_S = 0.5
"""A worker checks this often [s] whether its parent is still alive."""
PR_SET_PDEATHSIG = 1
"""Linux prctl(2) option: the signal a process receives when its parent dies."""
ORPHAN_EXIT_CODE = 1
STOP_JOIN_S = 5.0
"""How long [s] a terminated worker may take to exit before it is killed."""


class TrialTimeoutError(Exception):
    """The trial ran past its wall-clock budget."""


def effective_workers(requested: int | None, trials: int) -> int:
    """Local worker processes: as requested (default: every core), capped at the number of trials and
    of cores (1000 workers for 2 trials would fork 1000 processes for nothing); at least 1."""
    cores = os.cpu_count() or 1
    return max(1, min(requested or cores, cores, trials))


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent_pid:
            os._exit(ORPHAN_EXIT_CODE)


def worker_init(parent_pid: int) -> None:
    """A local worker's start: ignore SIGINT (the parent stops its workers), take the default SIGTERM
    (a fork inherits the parent's handler), and exit when the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
        except (OSError, AttributeError):     # pragma: no cover - no libc prctl: the watchdog remains
            pass
    if os.getppid() != parent_pid:              # the parent died before prctl took effect
        os._exit(ORPHAN_EXIT_CODE)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="armbug-parent-watchdog").start()


def _local_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, initializer=worker_init, initargs=(os.getpid(),))


def stop_pool(executor: ProcessPoolExecutor) -> None:
    """Terminate and join every worker process of a local pool (none is left running)."""
    processes = list((getattr(executor, "_processes", None) or {}).values())   # the pool's own table
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + STOP_JOIN_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(STOP_JOIN_S)
    executor.shutdown(wait=False, cancel_futures=True)


def run_armbug_trial(spec: TrialSpec) -> tuple[str, dict[str, Any], Any]:
    """The real trial: (status, metrics, trajectory). Imports the simulation layer on first use."""
    from ..core.scenario import make_scenario
    from ..trial import run_trial_config

    result = run_trial_config(make_scenario(spec.suite, spec.seed, spec.config.arm()), spec.config)
    return result.status, result.metrics, result.trajectory


def armbug_wall_budget_s(spec: TrialSpec, floor_s: float) -> float:
    """The real trial's wall-clock budget [s]: floor_s, or WALL_S_PER_SIM_S x its time limit if more."""
    from ..core.scenario import make_scenario
    from ..trial import trial_time_limit_s

    scenario = make_scenario(spec.suite, spec.seed, spec.config.arm())
    return max(floor_s, WALL_S_PER_SIM_S * trial_time_limit_s(scenario, spec.config))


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


def _in_watched_thread(trial_fn: TrialFunction, spec: TrialSpec, seconds: float) -> tuple[str, dict[str, Any], Any]:
    """trial_fn(spec) in a daemon thread joined for `seconds` [s]: the wall-clock limit where SIGALRM
    cannot be used (a Dask worker's thread). A trial past it is abandoned (it stops at its max_time)."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = trial_fn(spec)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True, name="armbug-trial")
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        raise TrialTimeoutError(f"wall-clock timeout after {seconds:g} s")
    if "error" in box:
        raise box["error"]
    value: tuple[str, dict[str, Any], Any] = box["value"]
    return value


def _run_limited(trial_fn: TrialFunction, spec: TrialSpec, seconds: float) -> tuple[str, dict[str, Any], Any]:
    """trial_fn(spec) within `seconds` [s] of wall clock, else TrialTimeoutError (both execution paths)."""
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        with _wall_clock_limit(seconds):
            return trial_fn(spec)
    return _in_watched_thread(trial_fn, spec, seconds)


def execute_payload(payload: dict[str, Any], timeout_s: float, trajectory_dir: str | None,
                    trial_fn: TrialFunction = run_armbug_trial) -> dict[str, Any]:
    """Run one trial in a worker from its payload (TrialSpec.to_payload); never raises for the
    trial's own failures. The trajectory, if asked for, goes to trajectory_dir/<key>.npz (written
    by the worker, uncompressed: what comes back is the compact result row only)."""
    start = time.perf_counter()
    try:
        spec = TrialSpec.from_payload(payload)
        budget_s = armbug_wall_budget_s(spec, timeout_s) if trial_fn is run_armbug_trial else timeout_s
        status, metrics, trajectory = _run_limited(trial_fn, spec, budget_s)
        if trajectory_dir is not None and trajectory is not None:
            write_atomic(Path(trajectory_dir) / f"{spec.key}.npz",
                         partial(trajectory.save_npz, compress=False), "trajectory")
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
            self.executor: Executor = _local_pool(workers)
            return
        self._client = _dask_client(scheduler)
        self.executor = self._client.get_executor()

    def renew(self) -> None:
        """Shut the broken local pool down and start a fresh one."""
        if isinstance(self.executor, ProcessPoolExecutor):
            stop_pool(self.executor)
        self.executor = _local_pool(self.count)

    def close(self, stop: bool = False) -> None:
        """Stop the pool (and disconnect from the cluster); `stop`: terminate the local workers now."""
        if self._client is not None:
            self.executor.shutdown(wait=False)          # Dask's executor has no cancel_futures
            self._client.close()
        elif stop and isinstance(self.executor, ProcessPoolExecutor):
            stop_pool(self.executor)
        else:
            self.executor.shutdown(wait=False, cancel_futures=True)


def check_scheduler(scheduler: str) -> None:
    """A scheduler address of the form tcp://HOST:PORT with Dask installed, or InputError (checked
    before a store is created)."""
    host, sep, port = scheduler.removeprefix("tcp://").rpartition(":")
    if not scheduler.startswith("tcp://") or not sep or not host or not port.isdigit() or len(port) > PORT_DIGITS:
        raise InputError("--scheduler", f"must be tcp://HOST:PORT, got {scheduler!r}")
    if not 1 <= int(port) <= MAX_PORT:
        raise InputError("--scheduler", f"port must be between 1 and {MAX_PORT}, got {port}")
    if importlib.util.find_spec("distributed") is None:
        raise InputError("--scheduler", "needs Dask: pip install 'armbug[dask]'")


def check_scheduler_reachable(scheduler: str) -> None:
    """A TCP connection to the scheduler's HOST:PORT opens within SCHEDULER_CONNECT_S, or InputError:
    checked before a store is created, so an unreachable cluster leaves nothing behind."""
    import socket

    host, _, port = scheduler.removeprefix("tcp://").rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=SCHEDULER_CONNECT_S).close()
    except OSError as exc:
        raise InputError("--scheduler", f"cannot reach {scheduler}: {exc.strerror or exc}") from None


def _dask_client(scheduler: str) -> Any:
    """A Dask client of the cluster at tcp://HOST:PORT, or InputError."""
    check_scheduler(scheduler)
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
                result = future.result()
            except BrokenProcessPool:
                suspects.append((spec, attempt))
                continue
            except Exception as exc:  # noqa: BLE001 - e.g. Dask's KilledWorker
                if attempt < MAX_ATTEMPTS:
                    self.queue.appendleft((spec, attempt + 1))
                else:
                    self.died(spec, attempt, f"{type(exc).__name__}: {exc}")
                continue
            self.sink(spec, result, attempt)      # the sink's own failure (e.g. the store's) is not the worker's
        return suspects

    def recover(self, suspects: list[tuple[TrialSpec, int]]) -> None:
        """The pool is broken: every trial still in it is a suspect. Re-run each alone."""
        suspects += list(self.pending.values())
        self.pending.clear()
        self.pool.renew()
        for spec, attempt in suspects:
            solo = _local_pool(1)
            try:
                self.sink(spec, solo.submit(*self._args(spec)).result(), attempt + 1)
            except BrokenProcessPool:
                self.died(spec, attempt + 1, f"worker process died running this trial ({attempt + 1} attempts)")
            finally:
                stop_pool(solo)

    def drain(self) -> None:
        """Hand every result that has already arrived to the sink (before stopping the workers)."""
        for future, (spec, attempt) in list(self.pending.items()):
            if future.done() and not future.cancelled() and future.exception() is None:
                self.sink(spec, future.result(), attempt)
                del self.pending[future]


def execute_specs(specs: list[TrialSpec], sink: ResultSink, workers: int, scheduler: str | None = None,
                  timeout_s: float = DEFAULT_TRIAL_TIMEOUT_S, trajectory_dir: str | Path | None = None,
                  trial_fn: TrialFunction = run_armbug_trial, longest_first: bool = False) -> None:
    """Run every spec on `workers` processes (or the Dask cluster at `scheduler`), handing each
    result to `sink` as it arrives; `timeout_s` [s] is each trial's wall-clock budget. Local workers
    are capped at the number of trials and cores (effective_workers). `longest_first`: hand the
    trials out by decreasing expected cost (experiments.schedule), so the workers finish together.
    On any exception (Ctrl-C, SIGTERM) the arrived results are stored and every worker is stopped
    before it propagates."""
    if scheduler is None:
        workers = effective_workers(workers, len(specs))
    pool = Workers(workers, scheduler)
    traj_dir = None if trajectory_dir is None else str(trajectory_dir)
    run = _Run(pool, timeout_s, traj_dir, trial_fn, sink)
    run.queue.extend((s, 1) for s in (schedule.longest_first(specs) if longest_first else specs))
    try:
        while run.queue or run.pending:
            healthy = run.fill()
            suspects = run.collect()
            if (suspects or not healthy) and pool.renewable:
                run.recover(suspects)
    except BaseException:
        try:
            run.drain()
        finally:
            pool.close(stop=True)
        raise
    pool.close()
