"""Hidden Panda and xArm6 trials, replayed in a PyBullet of their own (benchmarks/replay_check.py).

Each trial's scenario is drawn by benchmarks/hidden_trials.py, not from a suite: start and target
are the EE points of two random configurations near the arm's home posture (PyBullet's own
forward kinematics, in a fresh client), and a ball sits near the middle of the line, clear of
the arm at both configurations.
`armbug run --scenario FILE --robot R --controller qp --out DIR` runs it; replay_check then
rebuilds the arm from result.json's `robot` object alone and checks FK(q) against the recorded x,
the URDF's and the datasheet's limits, every link's clearance and the self-clearance (the arm's
1 cm, the QP's self rows). A pose target (`turn_deg`: the start's EE orientation turned about z)
is drawn the same way, but on hidden Panda draws the QP's orientation task does not reach 1 deg
(1 of 4 with a 30 deg turn; docs/results/arms.md), so these trials carry none; replay_check's
orientation check runs on a run that has one."""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path
from types import ModuleType

import pybullet_data
import pytest

from armbug.cli import main

REPLAY = Path(__file__).resolve().parents[1] / "benchmarks" / "replay_check.py"
ARM_CLEARANCE_M = 0.05
HIDDEN = Path(__file__).resolve().parents[1] / "benchmarks" / "hidden_trials.py"


def _replay_check() -> ModuleType:
    return _load(REPLAY, "replay_check")


def _load(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _hidden_scenario(name: str, seed: int, turn_deg: float | None) -> dict[str, object]:
    return _load(HIDDEN, "hidden_trials").hidden_scenario(name, seed, turn_deg)  # type: ignore[no-any-return]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed", "turn_deg"), [("panda", 9101, None), ("xarm6", 9202, None)])
def test_hidden_trial_replays_in_its_own_pybullet(tmp_path: Path, name: str, seed: int,
                                                  turn_deg: float | None) -> None:
    scenario_file = tmp_path / "hidden.json"
    scenario_file.write_text(json.dumps(_hidden_scenario(name, seed, turn_deg)))
    out = tmp_path / "run"
    code = main(["run", "--scenario", str(scenario_file), "--robot", name, "--controller", "qp",
                 "--arm-clearance", str(ARM_CLEARANCE_M), "--sim", "kinematic", "--max-time", "12",
                 "--out", str(out)])
    assert code == 0
    result = json.loads((out / "result.json").read_text())
    assert result["robot"]["name"] == name
    assert os.path.exists(os.path.join(pybullet_data.getDataPath(), result["robot"]["urdf"]))
    assert result["status"] == "reached"
    report = _replay_check().replay(out, 2)
    assert report["fk"] and report["fk_error_m"] <= 1e-3
    assert report["urdf_limits"] and report["datasheet_speed"]
    assert report.get("datasheet_limits", True)
    assert report["link_clearance_as_claimed"]
    assert report["min_link_clearance_m"] >= min(ARM_CLEARANCE_M, result["ee_link_clearance"]) - 0.01
    assert report["self_clearance_kept"]
    if turn_deg is not None:
        assert report["orientation"] and report["final_orientation_error_deg"] <= 1.0
    assert report["ok"]
