"""Sweeps: config validation, the results store, resume after SIGKILL, faults, Dask, report."""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import pytest

from armbug import InputError
from armbug.cli import main
from armbug.experiments.report import group_rows, markdown_report, wilson_interval
from armbug.experiments.store import ResultsStore, export_csv
from armbug.experiments.sweep import run_sweep
from armbug.experiments.sweep_config import parse_sweep_config

SMALL = {"grid": {"planners": ["boundary-following", "go-to-goal"], "sims": ["point"], "suites": ["seed"],
                  "seeds": {"start": 0, "count": 4}, "noise": [0.0, 0.005]}}


def _specs(doc=SMALL):
    return list(parse_sweep_config(doc).specs)


def fake_trial(spec):
    """Fast stand-in: status and metrics derived from the seed, no simulation."""
    return ("reached" if spec.seed % 2 == 0 else "timeout"), {"time": float(spec.seed), "mode_switches": 1}, None


def raising_trial(spec):
    if spec.seed == 2:
        raise RuntimeError("planner exploded")
    return fake_trial(spec)


def killing_trial(spec):
    if spec.seed == 1:
        os.kill(os.getpid(), signal.SIGKILL)      # the worker dies, every time
    return fake_trial(spec)


def sleeping_trial(spec):
    if spec.seed == 3:
        time.sleep(30)
    return fake_trial(spec)


# -- config -----------------------------------------------------------------------------------

def test_grid_expands_to_the_product():
    specs = _specs()
    assert len(specs) == 2 * 1 * 1 * 4 * 2          # planners x sims x suites x seeds x noise
    assert len({s.key for s in specs}) == len(specs)
    doc = {**SMALL, "params": {"boundary-following.fat_guard": [0.0, 0.01, 0.02]}}
    assert len(_specs(doc)) == (3 + 1) * 4 * 2


def test_point_sim_ignores_the_controller_axis():
    doc = {"grid": {**SMALL["grid"], "controllers": ["dls", "qp"]}}
    assert len(_specs(doc)) == len(_specs())


@pytest.mark.parametrize(("doc", "field"), [
    ({}, "grid"),
    ({"grid": {"planners": ["bug3"], "seeds": [0]}}, "grid.planners"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0], "sims": "point"}}, "grid.sims"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": {"start": -1, "count": 2}}}, "grid.seeds.start"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": {"count": 2.5}}}, "grid.seeds.count"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0], "noise": [float("nan")]}}, "grid.noise[0]"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0], "noise": ["loud"]}}, "grid.noise[0]"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0], "colour": ["red"]}}, "grid.colour"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0]}, "extra": {}}, "extra"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0]}, "params": {"go-to-goal.nope": [1]}}, "go-to-goal.nope"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0]}, "params": {"boundary-following.fat_guard": [0.1]}},
     "params.boundary-following.fat_guard"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": [0]}, "sweep": {"max_trials": 0}}, "sweep.max_trials"),
    ({"grid": {"planners": ["go-to-goal"], "seeds": {"count": 10**6}}}, "grid"),
])
def test_bad_configs_name_the_field(doc, field):
    with pytest.raises(InputError) as info:
        parse_sweep_config(doc)
    assert info.value.field == field


def test_bad_config_files_exit_2_and_write_nothing(tmp_path, capsys):
    cases = {
        "not_toml.toml": "[grid\nplanners = 3",
        "nan.toml": '[grid]\nplanners = ["go-to-goal"]\nseeds = [0]\nnoise = [nan]\n',
        "types.toml": '[grid]\nplanners = "go-to-goal"\nseeds = [0]\n',
        "huge.toml": '[grid]\nplanners = ["go-to-goal"]\nseeds = { start = 0, count = 5000 }\n'
                     '[sweep]\nmax_trials = 1000\n',
        "binary.toml": b"\xff\xfe\x00garbage",
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode())
        store = tmp_path / f"{name}.sqlite"
        assert main(["sweep", str(path), "--store", str(store), "--workers", "1"]) == 2, name
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error" in err[0], (name, err)
        assert not store.exists(), name


def test_huge_grid_limit_is_configurable_on_the_command_line(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('[grid]\nplanners = ["go-to-goal"]\nsims = ["point"]\nseeds = { start = 0, count = 50 }\n')
    assert main(["sweep", str(path), "--store", str(tmp_path / "s.sqlite"), "--max-trials", "10"]) == 2
    assert "over the limit of 10" in capsys.readouterr().err


# -- running ----------------------------------------------------------------------------------

def test_sweep_writes_every_trial_once_and_resumes(tmp_path):
    specs = _specs()
    with ResultsStore(tmp_path / "s.sqlite") as store:
        first = run_sweep(specs[:5], store, workers=2, trial_fn=fake_trial, progress=False)
        assert first.ran == 5 and store.count() == 5
        second = run_sweep(specs, store, workers=2, trial_fn=fake_trial, progress=False)
        assert second.skipped == 5 and second.ran == len(specs) - 5
        rows = list(store.rows())
    assert sorted(r["key"] for r in rows) == sorted(s.key for s in specs)
    assert all(r["status"] == ("reached" if r["seed"] % 2 == 0 else "timeout") for r in rows)


def test_a_trial_that_raises_is_an_error_and_the_sweep_goes_on(tmp_path):
    specs = _specs()
    with ResultsStore(tmp_path / "s.sqlite") as store:
        summary = run_sweep(specs, store, workers=2, trial_fn=raising_trial, progress=False)
        rows = list(store.rows())
    assert len(rows) == len(specs)
    errors = [r for r in rows if r["status"] == "error"]
    assert errors and all(r["seed"] == 2 for r in errors)
    assert all("planner exploded" in r["error"] for r in errors)
    assert summary.errors == len(errors) == len([s for s in specs if s.seed == 2])


def test_a_failing_result_sink_stops_the_run_instead_of_rerunning_the_trial():
    """The sink's own failure (e.g. the store's disk is full) is raised, once; the trial is not
    re-run as if its worker had been lost."""
    from armbug.experiments.executor import execute_specs

    specs = _specs()[:4]
    calls = []

    def full_disk(spec, row, attempts):
        calls.append((spec.key, attempts))
        raise OSError("No space left on device")

    with pytest.raises(OSError, match="No space left"):
        execute_specs(specs, full_disk, 1, trial_fn=fake_trial)
    assert calls and all(attempts == 1 for _, attempts in calls)
    assert len({key for key, _ in calls}) == len(calls)          # no trial handed over twice


@pytest.mark.slow
def test_a_killed_worker_loses_only_its_own_trial(tmp_path):
    specs = _specs()
    with ResultsStore(tmp_path / "s.sqlite") as store:
        summary = run_sweep(specs, store, workers=2, trial_fn=killing_trial, progress=False)
        rows = list(store.rows())
    assert sorted(r["key"] for r in rows) == sorted(s.key for s in specs)
    killed = [r for r in rows if r["seed"] == 1]
    assert len(killed) == len([s for s in specs if s.seed == 1]) > 0
    for r in killed:
        assert r["status"] == "error" and "died" in r["error"] and r["attempts"] == 2
    for r in rows:
        if r["seed"] != 1:                            # the others ran and kept their own results
            assert r["status"] == ("reached" if r["seed"] % 2 == 0 else "timeout")
    assert summary.errors == len(killed)


@pytest.mark.slow
def test_per_trial_wall_clock_timeout(tmp_path):
    specs = [s for s in _specs() if s.seed in (2, 3)]
    start = time.perf_counter()
    with ResultsStore(tmp_path / "s.sqlite") as store:
        run_sweep(specs, store, workers=2, timeout_s=0.5, trial_fn=sleeping_trial, progress=False)
        rows = list(store.rows())
    assert time.perf_counter() - start < 20          # the 30 s sleepers were cut off
    assert sorted(r["key"] for r in rows) == sorted(s.key for s in specs)
    assert {r["seed"] for r in rows} == {2, 3}
    for r in rows:
        assert (r["status"] == "error" and "timeout" in r["error"]) if r["seed"] == 3 else r["status"] == "reached"


def test_real_trials_and_export(tmp_path):
    doc = {"grid": {"planners": ["boundary-following"], "sims": ["point"], "suites": ["seed", "wide"],
                    "seeds": [0, 1], "noise": [0.0]}}
    store_path = tmp_path / "s.sqlite"
    with ResultsStore(store_path) as store:
        run_sweep(_specs(doc), store, workers=1, save_trajectories=True, progress=False)
        assert export_csv(store, tmp_path / "out.csv") == 4
        traj_dir = store.trajectory_dir
    with (tmp_path / "out.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for column in ("key", "planner", "controller", "sim", "suite", "seed", "status", "path_ratio",
                   "min_clearance_ee", "mode_switches", "version"):
        assert column in rows[0]
    assert all(r["status"] == "reached" for r in rows)
    assert sorted(p.stem for p in traj_dir.glob("*.npz")) == sorted(r["key"] for r in rows)


SWEEP_SCRIPT = textwrap.dedent("""
    [grid]
    planners = ["boundary-following"]
    sims = ["kinematic"]
    suites = ["seed"]
    seeds = { start = 0, count = 24 }
""")


def _count(store_path):
    try:
        with sqlite3.connect(store_path, timeout=1) as db:
            return db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.Error:
        return 0


@pytest.mark.slow
def test_sigkill_mid_sweep_then_resume_gives_every_trial_exactly_once(tmp_path):
    config = tmp_path / "sweep.toml"
    config.write_text(SWEEP_SCRIPT)
    store = tmp_path / "store.sqlite"
    cmd = [sys.executable, "-m", "armbug.cli", "sweep", str(config), "--store", str(store), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 60
    while _count(store) < 4 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)                      # the sweep and its workers
    proc.wait()
    partial = _count(store)
    assert 0 < partial < 24, "the kill must land mid-sweep"
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{partial} already in the store" in done.stdout
    with sqlite3.connect(store) as db:
        keys = [k for (k,) in db.execute("SELECT key FROM trials")]
        metrics = [json.loads(m) for (m,) in db.execute("SELECT metrics FROM trials")]
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert len(keys) == len(set(keys)) == 24
    assert all("path_ratio" in m for m in metrics)


def test_dask_local_cluster_gives_the_same_rows_as_the_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    doc = {"grid": {"planners": ["boundary-following", "potential-field"], "sims": ["point"], "suites": ["seed"],
                    "seeds": [0, 1, 2], "noise": [0.0, 0.003]}}
    specs = _specs(doc)
    with ResultsStore(tmp_path / "local.sqlite") as store:
        run_sweep(specs, store, workers=2, progress=False)
        local = {r["key"]: r for r in store.rows()}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with ResultsStore(tmp_path / "dask.sqlite") as store:
            run_sweep(specs, store, workers=2, scheduler=cl.scheduler_address, progress=False)
            remote = {r["key"]: r for r in store.rows()}
    assert local.keys() == remote.keys()
    for key, row in local.items():
        other = remote[key]
        for column in ("status", "path_length", "min_clearance_ee", "mode_switches", "time"):
            assert row[column] == other[column], (key, column)


# -- report -----------------------------------------------------------------------------------

def test_wilson_interval_against_known_values():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)


def test_report_groups_and_markdown(tmp_path, capsys):
    specs = _specs()
    store_path = tmp_path / "s.sqlite"
    with ResultsStore(store_path) as store:
        run_sweep(specs, store, workers=1, trial_fn=fake_trial, progress=False)
        groups = group_rows(store.rows())
    assert len(groups) == 4                                       # planners x noise
    assert all(g["n"] == 4 and g["reached"] == 2 for g in groups)
    md = markdown_report(groups)
    assert md.count("\n") == 2 + 4
    assert main(["report", str(store_path), "--md", str(tmp_path / "r.md")]) == 0
    assert (tmp_path / "r.md").read_text() == md
    assert "boundary-following" in capsys.readouterr().out
    assert main(["report", str(tmp_path / "missing.sqlite")]) == 2


def test_report_replay_needs_saved_trajectories(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('[grid]\nplanners = ["go-to-goal"]\nsims = ["point"]\nseeds = [0]\n')
    store = tmp_path / "s.sqlite"
    assert main(["sweep", str(path), "--store", str(store), "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["report", str(store), "--html", str(tmp_path / "r.html"), "--replay", "go-to-goal:seed:0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "save_trajectories = true" in err[0], err
    path.write_text(path.read_text() + "[sweep]\nsave_trajectories = true\n")
    store2 = tmp_path / "s2.sqlite"
    assert main(["sweep", str(path), "--store", str(store2), "--workers", "1", "--quiet"]) == 0
    with ResultsStore(store2) as s:
        [row] = list(s.rows())
        assert s.trajectory_path(row["key"]).is_file()


def resolving_trial(spec):
    """Stand-in that reports the robot it resolved (as a real trial's result.json does); seed 2 raises."""
    if spec.seed == 2:
        raise RuntimeError("planner exploded")
    return "reached", {"time": 1.0, "robot": {"name": "point", "urdf": None, "ee_link": None, "dof": 0}}, None


def test_an_errored_trial_groups_with_its_configuration_and_the_resolved_robot_is_shown(tmp_path):
    specs = [s for s in _specs() if s.config.robot == "auto"]
    with ResultsStore(tmp_path / "s.sqlite") as store:
        run_sweep(specs, store, workers=1, trial_fn=resolving_trial, progress=False)
        rows = list(store.rows())
    assert {r["robot"] for r in rows} == {"auto"}              # the stored configuration is kept
    assert {r.get("robot_name") for r in rows if r["status"] != "error"} == {"point"}
    groups = group_rows(rows)
    assert len(groups) == 4                                   # 2 planners x 2 noise levels: no error group
    assert all(g["robot"] == "point" and g["n"] == 4 and g["error"] == 1 for g in groups)
