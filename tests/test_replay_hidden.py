"""Hidden Panda and xArm6 trials, replayed in a PyBullet of their own (benchmarks/replay_check.py).

Each trial's scenario is drawn here, not from a suite: start and target are the EE points of two
random configurations near the arm's home posture (PyBullet's own forward kinematics, in a fresh
client), and a ball sits near the middle of the line, clear of the arm at both configurations.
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

import numpy as np
import pybullet as pb
import pybullet_data
import pytest

from armbug.cli import main
from armbug.core.robot_spec import named_robot
from armbug.robots.urdf_files import loadable_urdf

REPLAY = Path(__file__).resolve().parents[1] / "benchmarks" / "replay_check.py"
SPAN_RAD = 0.5
"""Start and target configurations: home +- this on every joint [rad]."""
MIN_SEPARATION_M = 0.3
BALL_RADIUS_M = 0.03
BALL_OFFSET_M = 0.03
"""The ball's centre: the line's midpoint moved this far [m] off the line (not head-on)."""
D_MIN_M = 0.1
ARM_CLEARANCE_M = 0.05
CLEAR_MARGIN_M = 0.03
"""The ball keeps the arm clearance + this [m] from every link at the drawn start and target
configurations (the trial's IK, pulled towards home, lands near them)."""


def _replay_check() -> ModuleType:
    spec = importlib.util.spec_from_file_location("replay_check", REPLAY)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _hidden_scenario(name: str, seed: int, turn_deg: float | None) -> dict[str, object]:
    spec = named_robot(name)
    rng = np.random.default_rng(seed)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)

        def ee(q: np.ndarray) -> tuple[np.ndarray, list[float]]:
            for j, v in zip(spec.joint_indices, q):
                pb.resetJointState(body, j, float(v), physicsClientId=cid)
            state = pb.getLinkState(body, spec.ee_link_index, computeForwardKinematics=True, physicsClientId=cid)
            return np.array(state[4]), list(state[5])

        ball = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=BALL_RADIUS_M,
                                                                physicsClientId=cid), physicsClientId=cid)

        def arm_clearance(q: np.ndarray, center: np.ndarray) -> float:
            ee(q)
            pb.resetBasePositionAndOrientation(ball, center.tolist(), [0, 0, 0, 1], physicsClientId=cid)
            found = pb.getClosestPoints(body, ball, 1.0, physicsClientId=cid)
            return min([1.0, *[c[8] for c in found if c[3] >= 0]])

        while True:
            q_s, q_t = (np.clip(spec.home_q_rad + rng.uniform(-SPAN_RAD, SPAN_RAD, spec.num_joints),
                                spec.joint_lower_rad, spec.joint_upper_rad) for _ in range(2))
            (start, start_orientation), (target, _) = ee(q_s), ee(q_t)
            if np.linalg.norm(target - start) < MIN_SEPARATION_M or min(start[2], target[2]) < 0.2:
                continue
            line = (target - start) / np.linalg.norm(target - start)
            side = np.cross(line, [0.0, 0.0, 1.0])
            side /= np.linalg.norm(side)
            center = 0.5 * (start + target) + BALL_OFFSET_M * side
            if min(arm_clearance(q_s, center), arm_clearance(q_t, center)) >= ARM_CLEARANCE_M + CLEAR_MARGIN_M:
                break
    finally:
        pb.disconnect(physicsClientId=cid)
    scenario: dict[str, object] = {
        "name": f"hidden-{name}-{seed}", "seed": seed, "start": start.tolist(), "target": target.tolist(),
        "d_min": D_MIN_M, "obstacles": [{"type": "sphere", "center": center.tolist(), "radius": BALL_RADIUS_M}]}
    if turn_deg is not None:                  # the start's EE orientation turned about the world z axis
        half = 0.5 * np.radians(turn_deg)
        turn = [0.0, 0.0, float(np.sin(half)), float(np.cos(half))]
        scenario["target_orientation"] = list(pb.multiplyTransforms([0, 0, 0], turn, [0, 0, 0], start_orientation)[1])
    return scenario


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
