"""Torque actuation end to end: the simulated arm, the trial loop, the record and its effort."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from pathlib import Path  # noqa: E402

from armbug import run_trial, seed_scenario  # noqa: E402
from armbug.cli import main  # noqa: E402
from armbug.core import iiwa  # noqa: E402
from armbug.core.config import TrialConfig  # noqa: E402
from armbug.core.errors import InputError  # noqa: E402
from armbug.robots._pybullet import pb  # noqa: E402
from armbug.robots.dynamics import ArmDynamics  # noqa: E402
from armbug.robots.torque_arm import TorqueArmSimulation  # noqa: E402
from armbug.trial import TrialResult  # noqa: E402

HOLD_TIME_S = 10.0
HOLD_DRIFT_M = 1e-3
D_MIN_SLACK_M = 0.005
TRACKING_ERROR_M = 0.01


@pytest.fixture(scope="module")
def dynamics() -> ArmDynamics:
    return ArmDynamics()


@pytest.fixture(scope="module")
def torque_trial() -> TrialResult:
    return run_trial(seed_scenario(0), actuation="torque")


def test_gravity_compensation_holds_the_arm(dynamics: ArmDynamics) -> None:
    sim = TorqueArmSimulation([])
    try:
        x0 = sim.ee_position_world()
        for _ in range(int(round(HOLD_TIME_S / sim.timestep_s))):
            q, qd = sim.joint_positions_rad(), sim.joint_velocities_rad_s()
            sim.step(dynamics.gravity_torque(q) + dynamics.joint_damping_n_m_s * qd)   # g + b qd
        drift = float(np.linalg.norm(sim.ee_position_world() - x0))
    finally:
        sim.close()
    assert drift < HOLD_DRIFT_M


def test_damping_compensation_makes_the_arm_the_model(dynamics: ArmDynamics) -> None:
    """PyBullet applies the URDF damping as -b qd: commanding tau + b qd, each step's velocity
    is Pinocchio's undamped forward dynamics (semi-implicit Euler) of tau to rounding."""
    assert np.all(dynamics.joint_damping_n_m_s > 0.0)          # the URDF's damping is on
    sim = TorqueArmSimulation([])
    try:
        sim.reset(iiwa.HOME_Q_RAD, np.full(iiwa.NUM_JOINTS, 0.3))
        wiggle_n_m = np.array([0.05, 0.05, 0.03, 0.03, 0.01, 0.005, 0.001])
        for k in range(240):
            q, qd = sim.joint_positions_rad(), sim.joint_velocities_rad_s()
            tau = dynamics.gravity_torque(q) + np.sin(k / 20.0) * wiggle_n_m
            qd_model = qd + sim.timestep_s * dynamics.forward_dynamics(q, qd, tau)
            sim.step(tau + dynamics.joint_damping_n_m_s * qd)
            np.testing.assert_allclose(sim.joint_velocities_rad_s(), qd_model, atol=1e-9)
    finally:
        sim.close()


def test_without_torque_the_arm_falls(dynamics: ArmDynamics) -> None:
    """The velocity motors really are off: zero torque lets gravity move the arm."""
    sim = TorqueArmSimulation([])
    try:
        x0 = sim.ee_position_world()
        for _ in range(60):
            sim.step(np.zeros(iiwa.NUM_JOINTS))
        assert np.linalg.norm(sim.ee_position_world() - x0) > 0.01
    finally:
        sim.close()


def test_torque_sim_uses_the_urdf_inertias(dynamics: ArmDynamics) -> None:
    sim = TorqueArmSimulation([])
    try:
        q = iiwa.HOME_Q_RAD + 0.3
        expected = np.array(pb.calculateMassMatrix(sim.robot_id, q.tolist(), physicsClientId=sim.client_id))
        assert np.max(np.abs(dynamics.mass_matrix(q) - expected)) <= 1e-6 * np.max(np.abs(expected))
    finally:
        sim.close()


def test_torque_trial_meets_the_bar(torque_trial: TrialResult) -> None:
    m, tr = torque_trial.metrics, torque_trial.trajectory
    assert torque_trial.status == "reached"
    assert m["min_clearance_ee"] >= torque_trial.scenario.d_min - D_MIN_SLACK_M
    assert np.all(np.abs(tr.tau[:-1]) <= iiwa.JOINT_TORQUE_LIMIT_NM)
    assert m["max_torque_ratio"] <= 1.0 and m["saturated_steps"] == 0
    assert m["tracking_error"] is not None and m["tracking_error"] <= TRACKING_ERROR_M
    assert m["max_joint_speed_ratio"] <= 1.0
    assert np.all(np.isnan(tr.tau[-1]))            # no step from the last row


def test_recorded_torques_reproduce_the_motion(torque_trial: TrialResult, dynamics: ArmDynamics) -> None:
    """Independent check: Pinocchio's forward dynamics of the recorded (q, qd, tau), integrated
    one semi-implicit step, gives the next recorded velocity."""
    tr = torque_trial.trajectory
    dt = float(tr.t[1] - tr.t[0])
    for k in range(0, len(tr) - 1, 37):
        tau_net = tr.tau[k] - dynamics.joint_damping_n_m_s * tr.qd[k]      # PyBullet's damping: -b qd
        qd_next = tr.qd[k] + dt * dynamics.forward_dynamics(tr.q[k], tr.qd[k], tau_net)
        np.testing.assert_allclose(qd_next, tr.qd[k + 1], atol=1e-6)


def test_recorded_gravity_is_g_of_q(torque_trial: TrialResult, dynamics: ArmDynamics) -> None:
    tr = torque_trial.trajectory
    for k in (0, len(tr) // 2, len(tr) - 1):
        np.testing.assert_allclose(tr.tau_gravity[k], dynamics.gravity_torque(tr.q[k]), atol=1e-9)


def test_velocity_actuation_records_the_motor_torques(dynamics: ArmDynamics) -> None:
    r = run_trial(seed_scenario(1))
    tr, m = r.trajectory, r.metrics
    assert np.all(np.isfinite(tr.tau[:-1])) and np.all(np.isfinite(tr.tau_gravity))
    np.testing.assert_allclose(tr.tau_gravity[5], dynamics.gravity_torque(tr.q[5]), rtol=1e-9, atol=1e-9)
    # At rest at the start the motors hold the arm up: the first torque is near g(q), and
    # moving costs less than holding, so effort_dynamic < effort_torque.
    assert m["effort_dynamic"] < m["effort_torque"]
    assert m["tracking_error"] is None and m["saturated_steps"] is None
    for name in ("effort_torque", "effort_dynamic", "energy", "effort_accel", "jerk_ee", "max_torque_ratio"):
        assert m[name] is not None and m[name] > 0.0


def test_kinematic_trial_has_no_torque_metrics() -> None:
    m = run_trial(seed_scenario(1), sim="kinematic").metrics
    assert m["effort_torque"] is None and m["effort_dynamic"] is None and m["energy"] is None
    assert m["jerk_ee"] is not None and m["effort_accel"] is not None


@pytest.mark.parametrize("sim", ["kinematic", "point"])
def test_torque_needs_the_dynamic_sim(sim: str, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    with pytest.raises(InputError, match="actuation"):
        TrialConfig(sim=sim, actuation="torque")
    out = tmp_path / "run"
    assert main(["run", "--seed", "0", "--sim", sim, "--actuation", "torque", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "actuation" in err[0]
    assert not out.exists()


def test_bench_csv_and_report_carry_the_effort(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import csv

    out = tmp_path / "bench"
    assert main(["bench", "--planners", "boundary-following-smooth", "--trials", "1", "--wide", "0",
                 "--actuation", "torque", "--workers", "1", "--quiet", "--out", str(out)]) == 0
    with (out / "results.csv").open(newline="") as fh:
        [row] = list(csv.DictReader(fh))
    for name in ("effort_torque", "effort_dynamic", "energy", "effort_accel", "jerk_ee", "max_torque_ratio",
                 "tracking_error"):
        assert float(row[name]) >= 0.0, name
    assert row["saturated_steps"] == "0" and row["actuation"] == "torque"
    capsys.readouterr()
    assert main(["report", str(out), "--md", str(tmp_path / "r.md")]) == 0
    text = (tmp_path / "r.md").read_text()
    assert "effort_dynamic [N²m²s]" in text and "actuation=torque" in text


def test_run_writes_tau_and_the_effort(tmp_path: Path) -> None:
    import json

    out = tmp_path / "run"
    assert main(["run", "--seed", "0", "--actuation", "torque", "--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["config"]["actuation"] == "torque" and result["saturated_steps"] == 0
    with np.load(out / "trajectory.npz") as data:
        assert data["tau"].shape == (result["steps"], iiwa.NUM_JOINTS)
        assert data["x_ref"].shape == (result["steps"], 3)
