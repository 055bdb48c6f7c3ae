"""Longest-first scheduling (experiments.schedule): the order of execution, never the results."""

from __future__ import annotations

import os
import time

from armbug.core.config import TrialConfig
from armbug.experiments import schedule
from armbug.experiments.bench import bench_specs, open_bench_store, run_bench
from armbug.experiments.executor import execute_specs


def _specs():
    return bench_specs(["go-to-goal", "potential-field", "boundary-following"], {"seed": 3, "wide": 1},
                       TrialConfig())


def test_longest_first_puts_potential_field_first_and_go_to_goal_last_stably():
    specs = _specs()
    ordered = schedule.longest_first(specs)
    assert sorted(s.key for s in ordered) == sorted(s.key for s in specs)
    planners = [s.planner for s in ordered]
    assert planners[:4] == ["potential-field"] * 4 and planners[-4:] == ["go-to-goal"] * 4
    assert [(s.suite, s.seed) for s in ordered[:4]] == [("seed", 0), ("seed", 1), ("seed", 2), ("wide", 0)]
    costs = [schedule.expected_cost(s) for s in ordered]
    assert costs == sorted(costs, reverse=True)


def test_expected_cost_scales_with_the_time_limit_and_the_controller():
    spec = _specs()[0]
    short = bench_specs(["go-to-goal"], {"seed": 1}, TrialConfig(max_time=3.0))[0]
    qp = bench_specs(["go-to-goal"], {"seed": 1}, TrialConfig(controller="qp"))[0]
    assert schedule.expected_cost(short) == schedule.expected_cost(spec) * 0.1
    assert schedule.expected_cost(qp) == schedule.expected_cost(spec) * schedule.CONTROLLER_COST["qp"]


def _pid_trial(spec):
    return "reached", {"time": float(spec.seed), "path_ratio": 1.0, "mode_switches": 0, "pid": os.getpid(),
                       "started_ns": time.monotonic_ns()}, None


def test_execute_specs_runs_longest_first_on_one_worker():
    started = {}
    specs = _specs()
    execute_specs(specs, lambda spec, row, attempts: started.update({spec.key: row["metrics"]["started_ns"]}), 1,
                  trial_fn=_pid_trial, longest_first=True)
    ran = sorted(started, key=started.__getitem__)                 # one worker: its order of execution
    assert ran == [s.key for s in schedule.longest_first(specs)]
    assert ran != [s.key for s in specs]


def test_bench_rows_and_store_keep_the_spec_order(tmp_path):
    specs = _specs()
    rows = run_bench(specs, 2, tmp_path, progress=False, trial_fn=_pid_trial)
    assert [r["key"] for r in rows] == [s.key for s in specs]
    store = open_bench_store(tmp_path)
    try:
        stored = list(store.rows())
    finally:
        store.close()
    assert [r["key"] for r in stored] == [s.key for s in specs]
    assert [r["time"] for r in stored] == [float(s.seed) for s in specs]


def test_sweep_hands_out_the_longest_trials_first(tmp_path):
    """A sweep's order of execution is the schedule's (one worker: exactly it), its store keyed
    by trial as before."""
    from armbug.experiments.store import ResultsStore
    from armbug.experiments.sweep import run_sweep

    specs = _specs()
    with ResultsStore(tmp_path / "sweep.sqlite") as store:
        run_sweep(specs, store, workers=1, trial_fn=_pid_trial, progress=False)
        stored = list(store.rows())
    ran = [r["key"] for r in sorted(stored, key=lambda r: r["started_ns"])]
    assert ran == [s.key for s in schedule.longest_first(specs)]
    assert sorted(ran) == sorted(s.key for s in specs)
