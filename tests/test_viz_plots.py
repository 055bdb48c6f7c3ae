"""Plots: every kind as PNG and SVG, not empty; the shortest-path polyline; bench folders and stores."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("matplotlib")
iio = pytest.importorskip("imageio.v3")

import armbug  # noqa: E402
from armbug.core.errors import InputError  # noqa: E402
from armbug.core.geometry import shortest_path_around_ball_m  # noqa: E402
from armbug.experiments.bench import summarize, write_outputs  # noqa: E402
from armbug.viz.plots import (  # noqa: E402
    BENCH_FIGURES,
    TRIAL_FIGURES,
    plot_bench,
    plot_path,
    plot_planner_clearances,
    plot_run,
    success_table,
)
from armbug.viz.records import TrialRecord, load_bench  # noqa: E402
from armbug.viz.shortest_path import polyline_length_m, shortest_path_polyline  # noqa: E402

MIN_DISTINCT_COLOURS = 30
MIN_STD = 5.0
SVG_NS = "{http://www.w3.org/2000/svg}"


def _check_png(path):
    image = np.asarray(iio.imread(path))[..., :3]
    assert image.shape[0] > 100 and image.shape[1] > 100
    assert image.std() > MIN_STD
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > MIN_DISTINCT_COLOURS


def _check_svg(path):
    root = ET.parse(path).getroot()
    assert root.tag == f"{SVG_NS}svg"
    assert sum(1 for _ in root.iter(f"{SVG_NS}path")) > 10         # something is drawn


def _check_outputs(paths, stems):
    assert sorted(p.name for p in paths) == sorted(f"{s}.{ext}" for s in stems for ext in ("png", "svg"))
    for p in paths:
        (_check_png if p.suffix == ".png" else _check_svg)(p)


@pytest.fixture(scope="module")
def results():
    scenario = armbug.seed_scenario(0)
    return {planner: armbug.run_trial(scenario, planner=planner, sim="kinematic")
            for planner in ("go-to-goal", "potential-field", "boundary-following")}


# -- shortest path ------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(8))
def test_shortest_path_polyline_matches_the_length_formula(seed):
    rng = np.random.default_rng(seed)
    center = rng.uniform(-0.2, 0.2, 3)
    radius = rng.uniform(0.1, 0.3)
    a = center + rng.normal(size=3) * 0.5
    b = center + rng.normal(size=3) * 0.5
    # The random pair misses the ball for these seeds; add one it blocks: b on the far side of the
    # ball from a, 17 deg off the line through the centre, within 3 r (so the segment passes within
    # 3 r sin(17 deg) < r of the centre).
    u = (a - center) / np.linalg.norm(a - center)
    w = np.cross(u, rng.normal(size=3))
    far = -u + math.tan(math.radians(17.0)) * w / np.linalg.norm(w)
    b_far = center + rng.uniform(1.2, 3.0) * radius * far / np.linalg.norm(far)
    blocked_seen = []
    for end in (b, b_far):
        assert np.linalg.norm(a - center) > radius and np.linalg.norm(end - center) > radius
        ab = end - a
        s = np.clip(-float((a - center) @ ab) / float(ab @ ab), 0.0, 1.0)
        blocked = bool(np.linalg.norm(a + s * ab - center) < radius)    # independent of armbug.geometry
        blocked_seen.append(blocked)
        poly = shortest_path_polyline(a, end, center, radius, arc_points=2000)
        expected = shortest_path_around_ball_m(a, end, center, radius)
        assert polyline_length_m(poly) == pytest.approx(expected, rel=1e-5)
        np.testing.assert_allclose(poly[0], a)
        np.testing.assert_allclose(poly[-1], end)
        if blocked:                                  # tangent, arc, tangent: no vertex inside the ball
            assert len(poly) > 2
            assert np.all(np.linalg.norm(poly - center, axis=1) >= radius * (1 - 1e-9))
            assert expected > np.linalg.norm(ab) + 1e-6
        else:
            assert len(poly) == 2
    assert blocked_seen[1]


def test_shortest_path_round_the_seed_obstacle():
    scen = armbug.seed_scenario(0)
    c = scen.obstacles[0].center_world
    poly = shortest_path_polyline(scen.start, scen.target, c, scen.d_min)
    assert len(poly) > 2                                       # blocked: tangent, arc, tangent
    np.testing.assert_allclose(poly[0], scen.start)
    np.testing.assert_allclose(poly[-1], scen.target)
    arc = poly[1:-1]
    np.testing.assert_allclose(np.linalg.norm(arc - c, axis=1), scen.d_min, rtol=1e-9)
    for end, tangent_point in ((poly[0], poly[1]), (poly[-1], poly[-2])):   # segments are tangent
        assert float((tangent_point - c) @ (end - tangent_point)) == pytest.approx(0.0, abs=1e-9)
    assert polyline_length_m(poly) == pytest.approx(shortest_path_around_ball_m(scen.start, scen.target, c,
                                                                               scen.d_min), rel=1e-3)
    straight = shortest_path_polyline(scen.start, scen.start + [0.0, -0.1, 0.1], c, scen.d_min)
    assert len(straight) == 2


# -- trial plots ---------------------------------------------------------------------------------------
def test_every_trial_plot_as_png_and_svg(results, tmp_path):
    paths = plot_run(results["boundary-following"], tmp_path)
    _check_outputs(paths, TRIAL_FIGURES)


def test_trial_plots_from_a_run_folder(tmp_path, results):
    result = results["boundary-following"]
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.json").write_text(result.scenario.to_json())
    result.trajectory.save_npz(run / "trajectory.npz")
    (run / "result.json").write_text(json.dumps(result.to_dict()))
    record = TrialRecord.from_run_dir(run)
    assert record.planner == "boundary-following" and record.mode_name(1) == "FOLLOW_BOUNDARY"
    paths = plot_path(run, tmp_path / "plots")
    _check_outputs(paths, TRIAL_FIGURES)


def test_point_sim_has_no_joint_speed_plot(tmp_path):
    result = armbug.run_trial(armbug.seed_scenario(2), sim="point")
    paths = plot_run(result, tmp_path)
    _check_outputs(paths, [k for k in TRIAL_FIGURES if k != "joint_speeds"])


def test_three_planners_clearances(results, tmp_path):
    paths = plot_planner_clearances(results, tmp_path)
    _check_outputs(paths, ["planner_clearances"])


def test_three_planners_clearances_of_point_trials_and_records(tmp_path):
    """The trials are run here (viz never runs one) and handed in as results or TrialRecords."""
    scenario = armbug.seed_scenario(1)
    results = {p: armbug.run_trial(scenario, planner=p, sim="point") for p in ("go-to-goal", "boundary-following")}
    records = {p: TrialRecord.from_result(r) for p, r in results.items()}
    _check_outputs(plot_planner_clearances(results, tmp_path, stem="pc"), ["pc"])
    _check_outputs(plot_planner_clearances(records, tmp_path / "rec", stem="pc"), ["pc"])


def test_planner_clearances_need_records(tmp_path):
    with pytest.raises(InputError, match="records"):
        plot_planner_clearances({}, tmp_path)


# -- bench plots ---------------------------------------------------------------------------------------
def _fake_rows():
    """Bench rows of every status for three planners and two suites (the metrics are made up)."""
    rng = np.random.default_rng(0)
    rows = []
    statuses = {"go-to-goal": ["collision"], "potential-field": ["deadlock", "reached"],
                "boundary-following": ["reached", "reached", "collision"]}
    for planner, choices in statuses.items():
        for suite, n in (("seed", 12), ("wide", 5)):
            for seed in range(n):
                status = choices[seed % len(choices)]
                reached = status == "reached"
                rows.append({"planner": planner, "controller": "dls", "sim": "kinematic", "suite": suite,
                             "seed": seed, "status": status, "time": float(rng.uniform(2, 5)),
                             "path_length": 0.8, "shortest_path": 0.8,
                             "path_ratio": float(rng.uniform(1.0, 1.2)) if reached else None,
                             "time_ratio": 1.1 if reached else None,
                             "min_clearance_ee": float(rng.uniform(0.05, 0.2)),
                             "min_clearance_arm": float(rng.uniform(0.0, 0.1)), "mode_switches": 2,
                             "max_joint_speed_ratio": 0.5, "min_joint_limit_margin": 0.3,
                             "longest_stall": 0.0, "final_error": 0.004, "wall_time": 0.2})
    return rows


@pytest.fixture
def bench_dir(tmp_path):
    rows = _fake_rows()
    write_outputs(tmp_path / "bench", rows, summarize(rows), {"sim": "kinematic", "controller": "dls"})
    return tmp_path / "bench"


def test_every_bench_plot_as_png_and_svg(bench_dir, tmp_path):
    paths = plot_bench(bench_dir, tmp_path / "plots")
    _check_outputs(paths, BENCH_FIGURES)
    assert sorted(plot_path(bench_dir, tmp_path / "p2")) == sorted(tmp_path / "p2" / p.name for p in paths)


def test_success_table_has_wilson_intervals(bench_dir):
    table = {(e["planner"], e["suite"]): e for e in success_table(load_bench(bench_dir))}
    bf = table[("boundary-following", "seed")]
    assert (bf["reached"], bf["trials"]) == (8, 12)
    assert bf["ci_low"] < 8 / 12 < bf["ci_high"]
    assert table[("go-to-goal", "seed")]["ci_low"] == pytest.approx(0.0, abs=1e-12)
    assert table[("go-to-goal", "seed")]["ci_high"] == pytest.approx(0.2425, abs=1e-3)   # Wilson, 0/12
    assert [e["planner"] for e in success_table(load_bench(bench_dir))][:2] == ["go-to-goal"] * 2


def test_bench_plots_from_a_sweep_store(tmp_path):
    from armbug.experiments.spec import TrialSpec
    from armbug.experiments.store import ResultsStore

    store_path = tmp_path / "s.sqlite"
    with ResultsStore(store_path) as store:
        for k, row in enumerate(_fake_rows()[:20]):
            spec = TrialSpec(suite=row["suite"], seed=row["seed"], planner=row["planner"],
                             controller=row["controller"], sim=row["sim"], noise=0.005 * (k % 2))
            metrics = {m: row[m] for m in ("time", "path_ratio", "min_clearance_ee", "min_clearance_arm",
                                           "mode_switches")}
            store.write(spec, row["status"], metrics, wall_time=0.1)
    data = load_bench(store_path)
    assert data.is_store and len(data.rows) == 20
    assert any("noise 0.005 m" in data.group_label(key) for key in data.groups())
    _check_outputs(plot_path(store_path, tmp_path / "plots"), BENCH_FIGURES)


def test_plot_path_rejects_other_folders(tmp_path):
    with pytest.raises(InputError, match="neither"):
        plot_path(tmp_path, tmp_path / "out")
    with pytest.raises(InputError, match="formats"):
        plot_bench(_fake_rows(), tmp_path, formats=("jpg",))


def test_matplotlib_state_untouched(results, tmp_path):
    """The plots use Figure objects only: no pyplot figure left open, no backend switch, no rcParams
    change."""
    import matplotlib
    import matplotlib.pyplot as plt

    figures, backend = plt.get_fignums(), matplotlib.get_backend()
    rc = {k: repr(v) for k, v in matplotlib.rcParams.items()}
    paths = plot_run(results["go-to-goal"], tmp_path)
    assert len(paths) == 2 * len(TRIAL_FIGURES)
    assert plt.get_fignums() == figures
    assert matplotlib.get_backend() == backend
    assert {k: repr(v) for k, v in matplotlib.rcParams.items()} == rc


def test_plots_and_records_never_load_the_trial_loop():
    """Viz draws records: importing the plots and records loads neither the trial loop nor a runner."""
    import subprocess
    import sys

    code = ("import sys, armbug.viz.plots, armbug.viz.records\n"
            "print(','.join(m for m in ('armbug.trial', 'armbug.experiments.bench', 'armbug.experiments.sweep')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
