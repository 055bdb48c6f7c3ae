"""Hidden Panda and xArm6 trials, replayed in a PyBullet of their own (benchmarks/replay_check.py).

Each trial's scenario is drawn by benchmarks/hidden_trials.py, not from a suite: start and target
are the EE points of two random configurations near the arm's home posture (PyBullet's own
forward kinematics, in a fresh client), and a ball sits near the middle of the line, clear of
the arm at both configurations.
`armbug run --scenario FILE --robot R --controller qp --out DIR` runs it; replay_check then
rebuilds the arm from result.json's `robot` object alone and checks FK(q) against the recorded x,
the URDF's and the datasheet's limits, every link's clearance and the self-clearance (the arm's
1 cm, the QP's self rows). The Panda's trial carries a pose target, the orientation of the drawn
target configuration (clear of the ball, so reachable), run with `--planner arm-aware` (a clear
pose-IK goal configuration, joint-space plans to it); replay_check then also checks the final
orientation error <= 1 deg against the quaternion (docs/results/arms.md: the hidden draws'
statistics). xArm6 7205 with a pose target: the arm reaches the position on another IK branch,
66 deg off, unless the supervisor plans to the pose goal only and tracks the plan to its end.
Panda 7102 with a pose target under boundary-following: the reactive path stops at the target
position 4 deg off (a timeout) unless the pose finish (supervisors/pose_finish.py) plans to the
pose goal configuration once the turn stalls."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import ModuleType

import pybullet_data
import pytest

from armbug.cli import main
from script_loader import load_script

REPLAY = Path(__file__).resolve().parents[1] / "benchmarks" / "replay_check.py"
ARM_CLEARANCE_M = 0.05
HIDDEN = Path(__file__).resolve().parents[1] / "benchmarks" / "hidden_trials.py"


def _replay_check() -> ModuleType:
    return load_script(REPLAY, "replay_check")




def _hidden_scenario(name: str, seed: int, target_pose: bool) -> dict[str, object]:
    return load_script(HIDDEN, "hidden_trials").hidden_scenario(  # type: ignore[no-any-return]
        name, seed, target_pose=target_pose)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed", "planner", "target_pose", "max_time_s"),
                         [("panda", 9105, "arm-aware", True, 12.0), ("xarm6", 9202, "boundary-following", False, 12.0),
                          ("xarm6", 7205, "arm-aware", True, 20.0), ("panda", 7102, "boundary-following", True, 8.0)])
def test_hidden_trial_replays_in_its_own_pybullet(tmp_path: Path, name: str, seed: int, planner: str,
                                                  target_pose: bool, max_time_s: float) -> None:
    scenario_file = tmp_path / "hidden.json"
    scenario_file.write_text(json.dumps(_hidden_scenario(name, seed, target_pose)))
    out = tmp_path / "run"
    code = main(["run", "--scenario", str(scenario_file), "--robot", name, "--controller", "qp", "--planner", planner,
                 "--arm-clearance", str(ARM_CLEARANCE_M), "--sim", "kinematic", "--max-time", str(max_time_s),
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
    if target_pose:
        assert report["orientation"] and report["final_orientation_error_deg"] <= 1.0
        assert result["pose_goal_found"]
    assert report["ok"]
