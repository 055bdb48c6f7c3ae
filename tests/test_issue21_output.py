"""Issue 21, "Output and help": the summary line, --help, progress, stdout under --gui, stale plots,
effective parameters in result.json, the package's namespace and run_trial's inputs."""

from __future__ import annotations

import io
import json
import os
import re
from dataclasses import fields

import numpy as np
import pytest

import armbug
from armbug.cli import build_parser, main
from armbug.cli.common import native_stdout_to_stderr
from armbug.control.qp import QpParams
from armbug.core import summary_line as summary
from armbug.core.config import PLANNER_NAMES
from armbug.experiments.progress import working
from armbug.planners import planner_class


def cli(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


def _help(*command):
    parser = build_parser()
    if not command:
        return parser.format_help()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sub.choices[command[0]].format_help()


# -- --help ------------------------------------------------------------------------------------------------

def test_help_prints_the_shortcut_defaults_as_values():
    text = " ".join(_help("run").split())
    tangent = next(f.default for f in fields(planner_class("boundary-following").Params) if f.name == "tangent")
    arm = QpParams().arm_clearance
    assert re.search(r"--tangent \{seed,goal,up\} .*?default " + tangent + r"\)", text)
    assert re.search(r"--arm-clearance D .*?default " + f"{arm:g}" + r"\)", text)
    assert "the qp default" not in text and "boundary-following default" not in text


@pytest.mark.parametrize("command", ["run", "bench", "sweep", "video", "scenario"])
def test_help_prints_integers_as_integers(command):
    text = _help(command)
    assert not re.search(r"\de[+-]\d", text), re.findall(r"\S*\de[+-]\d\S*", text)
    if command in ("run", "scenario", "video"):
        assert "<= 4294967295" in text


def test_param_help_names_every_planner_parameter():
    text = " ".join(_help("run").split())
    for planner in PLANNER_NAMES:
        for f in fields(planner_class(planner).Params):
            assert f"{f.name}=" in text, (planner, f.name)


@pytest.mark.parametrize("command", ["run", "bench", "sweep", "report", "video", "plot", "scenario", "export"])
def test_help_fits_80_columns_and_never_breaks_a_name(command, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    text = _help(command)
    assert max(len(line) for line in text.splitlines()) <= 80, [ln for ln in text.splitlines() if len(ln) > 80]
    assert not re.search(r"[a-z]-\n\s+[a-z]", text), "a name is broken at its hyphen"
    if command == "run":                                          # a long choice list: every name, whole
        for name in PLANNER_NAMES:
            assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text), name


def test_top_level_help_is_not_about_the_iiwa_alone():
    text = " ".join(_help().split())
    assert "iiwa" in text and "serial arms" in text and "plane" in text


# -- the summary line --------------------------------------------------------------------------------------

BASE = {"time": 12.5, "path_ratio": None, "min_clearance_ee": 0.2, "min_clearance_arm": 0.05, "mode_switches": 0,
        "robot": "iiwa", "fallback_count": None}


def test_a_supervised_summary_shows_fallbacks_planning_time_and_straight_ratio():
    line = summary.summary_line("clutter-3 arm-aware [kinematic]", "reached",
                                {**BASE, "fallback_count": 2, "fallback_time": 3.25, "planning_time": 2.5,
                                 "straight_ratio": 6.8}, dim=3)
    assert "2 fallbacks (3.25 s tracked)" in line and "planning 2.50 s" in line and "straight ratio 6.80" in line
    plain = summary.summary_line("seed-0 go-to-goal [point]", "reached", {**BASE, "path_ratio": 1.0}, dim=3)
    assert "fallback" not in plain and "planning" not in plain


def test_a_2d_path_ratio_without_the_plane_extra_names_the_extra(monkeypatch):
    monkeypatch.setattr(summary, "yardstick_available", lambda: False)
    line = summary.summary_line("seed-2d-0 bug2 [point]", "reached", BASE, dim=2)
    assert "path ratio n/a" in line and "pip install 'armbug[plane]'" in line
    assert "armbug[plane]" not in summary.summary_line("seed-0 x [point]", "reached", BASE, dim=3)
    monkeypatch.setattr(summary, "yardstick_available", lambda: True)
    assert "armbug[plane]" not in summary.summary_line("seed-2d-0 bug2 [point]", "timeout", BASE, dim=2)


# -- progress, stdout ----------------------------------------------------------------------------------

def test_working_prints_nothing_for_quick_work_and_lines_for_slow_work():
    quick, slow = io.StringIO(), io.StringIO()
    with working("scenario: x", stream=quick, first_s=0.5):
        pass
    with working("scenario: y", stream=slow, first_s=0.01, interval_s=0.02):
        import time
        time.sleep(0.1)
    assert quick.getvalue() == ""
    lines = slow.getvalue().splitlines()
    assert len(lines) >= 2 and lines[0].startswith("scenario: y: working") and lines[-1].startswith("scenario: y: done")


def test_video_reports_its_frames_on_stderr(tmp_path, capsys):
    out = tmp_path / "v.gif"
    assert cli(["video", "--sim", "point", "--max-time", 1, "--width", 64, "--height", 48, "--out", out]) == 0
    captured = capsys.readouterr()
    frames = re.search(r"(\d+) frames", captured.out).group(1)
    assert f"video: frames: {frames}/{frames} done" in captured.err
    assert "video:" not in captured.out
    assert cli(["video", "--sim", "point", "--max-time", 1, "--width", 64, "--height", 48, "--out", out,
                "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_native_output_under_the_gui_goes_to_stderr(capfd):
    with native_stdout_to_stderr():
        os.write(1, b"startThreads creating 1 threads.\n")
    print('{"status": "reached"}')
    out, err = capfd.readouterr()
    assert out == '{"status": "reached"}\n' and "startThreads" in err


# -- --out, result.json ------------------------------------------------------------------------------------

def test_run_out_into_an_old_folder_leaves_no_stale_plots(tmp_path, capsys):
    out = tmp_path / "run"
    (out / "plots").mkdir(parents=True)
    (out / "plots" / "path3d.png").write_bytes(b"old")
    (out / "plots" / "path3d.svg").write_text("old")
    assert cli(["run", "--sim", "point", "--max-time", 1, "--out", out]) == 0
    assert not (out / "plots").exists() and (out / "result.json").is_file()
    (out / "plots").mkdir()
    (out / "plots" / "notes.txt").write_text("mine")
    assert cli(["run", "--sim", "point", "--max-time", 1, "--out", out]) == 0
    assert (out / "plots" / "notes.txt").read_text() == "mine"
    assert "plots" in capsys.readouterr().err


def test_result_json_records_the_effective_parameters_and_reruns_from_them(tmp_path):
    scenario = armbug.seed_scenario(3)
    first = armbug.run_trial(scenario, sim="kinematic", controller="qp", max_time=0.4,
                             planner_params={"fat_guard": 0.02})
    data = json.loads(json.dumps(first.to_dict()))
    assert set(data["planner_params"]) == {f.name for f in fields(planner_class("boundary-following").Params)}
    assert data["planner_params"]["fat_guard"] == 0.02
    assert set(data["controller_params"]) == {f.name for f in fields(QpParams)}
    assert data["config"]["planner_params"] == {"fat_guard": 0.02}           # the key's inputs, unchanged
    again = armbug.run_trial(scenario, sim="kinematic", controller="qp", max_time=0.4,
                             planner_params=data["planner_params"], controller_params=data["controller_params"])
    np.testing.assert_array_equal(first.trajectory.q, again.trajectory.q)
    assert again.to_dict()["planner_params"] == data["planner_params"]


def test_point_sim_records_no_controller_parameters():
    data = armbug.run_trial(armbug.seed_scenario(0), sim="point", max_time=0.2).to_dict()
    assert data["controller_params"] == {} and data["planner_params"]["max_speed"] == 0.3


# -- the package -------------------------------------------------------------------------------------------

def test_dir_armbug_shows_the_public_names_only():
    names = dir(armbug)
    assert "run_trial" in names and "seed_scenario" in names
    assert not {"Any", "TYPE_CHECKING", "annotations"} & set(names)


def test_an_unknown_keyword_to_run_trial_is_an_input_error():
    with pytest.raises(armbug.InputError) as exc:
        armbug.run_trial(armbug.seed_scenario(0), sim="point", max_tiem=3.0)
    assert exc.value.field == "max_tiem" and "max_time" in str(exc.value)


def test_on_step_is_called_once_per_recorded_step():
    calls = []
    result = armbug.run_trial(armbug.seed_scenario(1), sim="point", on_step=lambda t, x, out: calls.append(t))
    assert len(calls) == len(result.trajectory.t)
    np.testing.assert_allclose(calls, result.trajectory.t)


def test_point_sim_with_the_qp_is_refused(tmp_path, capsys):
    out = tmp_path / "never"
    assert cli(["run", "--sim", "point", "--controller", "qp", "--out", out]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--controller" in err and "point" in err
    assert not out.exists()
    assert cli(["bench", "--sim", "point", "--controller", "qp", "--trials", 1, "--wide", 0]) == 2
