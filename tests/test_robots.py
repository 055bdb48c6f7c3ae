"""Robots as data: the named arms' data files, any URDF, and what follows from the model.

Checked against independent computations: PyBullet's own link order and forward kinematics in a
fresh client, the datasheet numbers written out here, and the URDF files themselves."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data
import pytest

from armbug.core.errors import InputError
from armbug.core.robot_spec import NAMED_ARMS, named_robot, robot_spec, urdf_robot
from armbug.core.scenario import make_scenario
from armbug.core.urdf import link_frames, read_urdf
from armbug.core.workspace import WorkspaceMap

DATA = pybullet_data.getDataPath()


@pytest.fixture(scope="module")
def client() -> int:
    cid = pb.connect(pb.DIRECT)
    yield cid
    pb.disconnect(physicsClientId=cid)


@pytest.mark.parametrize("name", NAMED_ARMS)
def test_link_order_and_fk_match_pybullet(name: str, client: int) -> None:
    """core.urdf's link indices are PyBullet's, and its pure-numpy FK is PyBullet's, at random q."""
    spec = named_robot(name)
    from armbug.robots.urdf_files import loadable_urdf

    body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=client)
    names = [pb.getJointInfo(body, j, physicsClientId=client)[12].decode()
             for j in range(pb.getNumJoints(body, physicsClientId=client))]
    assert tuple(names) == spec.link_names
    movable = [j for j in range(len(names)) if pb.getJointInfo(body, j, physicsClientId=client)[2] != pb.JOINT_FIXED]
    assert tuple(movable) == spec.joint_indices                  # fingers frozen: only the chain moves
    arm = read_urdf(spec.pybullet_file(), spec.ee_link)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = rng.uniform(spec.joint_lower_rad, spec.joint_upper_rad)
        for j, v in zip(spec.joint_indices, q):
            pb.resetJointState(body, j, float(v), physicsClientId=client)
        ours = link_frames(arm, q)[spec.ee_link_index][1]
        theirs = pb.getLinkState(body, spec.ee_link_index, computeForwardKinematics=True, physicsClientId=client)[4]
        assert np.allclose(ours, theirs, atol=1e-6)
    pb.removeBody(body, physicsClientId=client)


def test_datasheet_numbers() -> None:
    """The Panda's Franka limits, the xArm6's 180 deg/s, the iiwa's KUKA speeds: as cited."""
    panda = named_robot("panda")
    assert panda.num_joints == 7 and panda.ee_link == "panda_hand"
    assert np.allclose(panda.joint_speed_limit_rad_s, [2.175] * 4 + [2.61] * 3)
    assert np.allclose(panda.joint_torque_limit_n_m, [87.0] * 4 + [12.0] * 3)
    assert np.isclose(panda.joint_lower_rad[3], -3.0718) and np.isclose(panda.joint_upper_rad[5], 3.7525)
    xarm = named_robot("xarm6")
    assert xarm.num_joints == 6 and np.allclose(xarm.joint_speed_limit_rad_s, np.pi)
    iiwa = named_robot("iiwa")
    assert np.allclose(np.rad2deg(iiwa.joint_speed_limit_rad_s), [85, 85, 100, 75, 130, 135, 135])
    assert iiwa.record() == {"name": "iiwa", "urdf": "kuka_iiwa/model.urdf", "ee_link": "lbr_iiwa_link_7", "dof": 7}


def test_iiwa_data_file_is_the_old_constants() -> None:
    from armbug.core import iiwa

    spec = iiwa.IIWA14
    assert np.array_equal(spec.joint_lower_rad, iiwa.JOINT_LOWER_RAD)
    assert np.array_equal(spec.joint_upper_rad, iiwa.JOINT_UPPER_RAD)
    assert np.array_equal(spec.joint_speed_limit_rad_s, iiwa.JOINT_SPEED_LIMIT_RAD_S)
    assert np.array_equal(spec.joint_torque_limit_n_m, iiwa.JOINT_TORQUE_LIMIT_NM)
    assert np.array_equal(spec.home_q_rad, iiwa.HOME_Q_RAD)
    assert spec.ee_link_index == iiwa.EE_LINK_INDEX and spec.joint_indices == iiwa.JOINT_INDICES


def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


TWO_LINK = """<robot name="two"><link name="base"/><link name="a"><collision><geometry><box size="0.1 0.1 0.3"/>
</geometry></collision></link><link name="tip"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="5" {vel}/></joint>
<joint name="j2" type="revolute"><parent link="a"/><child link="tip"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
<limit lower="-2" upper="2" effort="5" {vel}/></joint></robot>"""


def test_any_urdf_limits_and_ee(tmp_path: Path) -> None:
    path = _write(tmp_path, "two.urdf", TWO_LINK.format(vel='velocity="1.5"'))
    spec = urdf_robot(path, "tip")
    assert spec.num_joints == 2 and np.allclose(spec.joint_speed_limit_rad_s, 1.5)
    assert np.allclose(spec.joint_lower_rad, [-1, -2]) and spec.record()["urdf"] == path
    no_speed = _write(tmp_path, "slow.urdf", TWO_LINK.format(vel=""))
    with pytest.raises(InputError, match="velocity limit"):
        urdf_robot(no_speed, "tip")
    assert np.allclose(urdf_robot(no_speed, "tip", 0.5).joint_speed_limit_rad_s, 0.5)
    assert named_robot("panda").record()["urdf"] == "franka_panda/panda.urdf"
    assert robot_spec("auto").name == "iiwa"


@pytest.mark.parametrize(("text", "link", "field", "problem"), [
    (None, "tip", "urdf", "no such file"),
    ("<robot><link name='a'", "tip", "urdf", "not a URDF"),
    (TWO_LINK.format(vel='velocity="1"'), "nope", "ee_link", "not a link"),
    ("<robot name='r'><link name='a'/><link name='b'/><joint name='f' type='fixed'><parent link='a'/>"
     "<child link='b'/></joint></robot>", "b", "urdf", "no movable joint"),
])
def test_bad_urdf_is_input_error(tmp_path: Path, text: str | None, link: str, field: str, problem: str) -> None:
    path = str(tmp_path / "missing.urdf") if text is None else _write(tmp_path, "bad.urdf", text)
    with pytest.raises(InputError, match=problem) as info:
        read_urdf(path, link)
    assert info.value.field == field


@pytest.mark.parametrize("args", [
    ["--urdf", "/nonexistent/arm.urdf", "--ee-link", "tip"],
    ["--urdf", "BAD", "--ee-link", "nope"],
    ["--urdf", "NOJOINT", "--ee-link", "b"],
    ["--robot", "panda", "--scenario", "FAR"],
])
def test_cli_bad_robot_exits_2_writes_nothing(tmp_path: Path, args: list[str]) -> None:
    bad = _write(tmp_path, "bad.urdf", TWO_LINK.format(vel='velocity="1"'))
    nojoint = _write(tmp_path, "nojoint.urdf", "<robot name='r'><link name='a'/><link name='b'/><joint name='f' "
                                               "type='fixed'><parent link='a'/><child link='b'/></joint></robot>")
    far = tmp_path / "far.json"
    far.write_text(json.dumps({"name": "iiwa-only", "seed": None, "start": [-0.4, -0.3, 1.1],
                               "target": [-0.4, 0.3, 0.25], "d_min": 0.2,
                               "obstacles": [{"type": "point", "center": [-0.4, 0.0, 0.7]}]}))
    args = [{"BAD": bad, "NOJOINT": nojoint, "FAR": str(far)}.get(a, a) for a in args]
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "armbug.cli", "run", "--sim", "kinematic", *args, "--out", str(out)],
                          capture_output=True, text=True, timeout=120, env={**os.environ})
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not out.exists()


def test_suites_follow_the_arm() -> None:
    """The Panda's seed scenario is the iiwa's mapped by reach about the shoulders (a similarity)."""
    iiwa, panda = make_scenario("seed", 3), make_scenario("seed", 3, named_robot("panda"))
    k = named_robot("panda").reach_m / named_robot("iiwa").reach_m
    assert panda.d_min == pytest.approx(k * iiwa.d_min)
    assert np.linalg.norm(panda.target - panda.start) == pytest.approx(k * np.linalg.norm(iiwa.target - iiwa.start))
    assert panda.start[0] > 0.0 > iiwa.start[0]                  # turned to face the Panda's front
    shoulder = named_robot("panda").shoulder_world_m
    assert np.linalg.norm(panda.start - shoulder) < named_robot("panda").reach_m
    assert make_scenario("seed", 3, named_robot("iiwa")) == iiwa
    clutter = WorkspaceMap(named_robot("xarm6")).scenario(make_scenario("clutter", 2))
    assert len(clutter.obstacles) == len(make_scenario("clutter", 2).obstacles)


@pytest.fixture(scope="module")
def panda_sim():
    from armbug.robots.iiwa import ArmSimulation

    sim = ArmSimulation([], "kinematic", spec=named_robot("panda"))
    yield sim
    sim.close()


def test_self_capsules_never_farther_than_meshes(panda_sim) -> None:
    """The capsule model's link-link distances hold the meshes' (PyBullet, same client) at random q."""
    spec = panda_sim.spec
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(6):
        panda_sim.reset(rng.uniform(spec.joint_lower_rad, spec.joint_upper_rad))
        capsules = {(int(r[0]), int(r[1])): r[2] for r in panda_sim.capsule_self_rows(0.05)}
        for (a, b), d in capsules.items():
            found = panda_sim.pair_closest_points(a, b, 0.2)
            if found:
                assert d <= min(c[8] for c in found) + 1e-4
                checked += 1
    assert checked > 0


def test_self_clearance_row_is_the_distance_rate(panda_sim) -> None:
    """SelfClearance's row -n^T (J_a - J_b) is minus d'(q) along qd: against finite differences of
    the capsule distance (an independent numpy computation of the capsules' distance)."""
    from armbug.control.base import ControlInput
    from armbug.control.constraints import RowBuffer, SelfClearance

    spec = panda_sim.spec
    q = spec.home_q_rad.copy()
    q[5] = 3.3                                       # fold the wrist: link 5 and the hand come near
    panda_sim.reset(q)
    rows = panda_sim.capsule_self_rows(0.05)
    assert rows, "the folded wrist brings a pair within 5 cm"
    constraint = SelfClearance(0.01, 0.05, 0.5)
    inp = ControlInput(q, panda_sim.ee_jacobian_world(), np.zeros(3), 1 / 240, self_rows=rows,
                       point_jacobians=panda_sim.point_jacobians_at_world)
    buffer = RowBuffer(spec.num_joints, link_joint_count=spec.link_joint_count)
    constraint.add_rows(inp, buffer)
    g, h = buffer.rows()
    assert g.shape[0] >= 1
    qd = np.random.default_rng(3).normal(size=spec.num_joints)
    eps = 1e-6
    pair = rows[0][:2]
    panda_sim.reset(q + eps * qd)
    after = {tuple(r[:2]): r[2] for r in panda_sim.capsule_self_rows(0.2)}[pair]
    rate = (after - rows[0][2]) / eps
    assert -g[0] @ qd == pytest.approx(rate, rel=1e-3, abs=1e-5)
    panda_sim.reset(q)


def test_a_touching_start_is_found(panda_sim) -> None:
    """touching_pair finds a configuration where two links touch; a fresh PyBullet client agrees."""
    from armbug.robots.self_collision import touching_pair
    from armbug.robots.urdf_files import loadable_urdf

    spec = panda_sim.spec
    rng = np.random.default_rng(11)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)
        for _ in range(40):
            q = rng.uniform(spec.joint_lower_rad, spec.joint_upper_rad)
            touch = touching_pair(panda_sim, q)
            if touch is None:
                continue
            a, b, _ = touch
            for j, v in zip(spec.joint_indices, q):
                pb.resetJointState(body, j, float(v), physicsClientId=cid)
            assert min(c[8] for c in pb.getClosestPoints(body, body, 0.01, a, b, physicsClientId=cid)) <= 0.0
            break
        else:
            pytest.fail("no self-touching configuration in 40 random draws")
        assert touching_pair(panda_sim, spec.home_q_rad) is None
    finally:
        pb.disconnect(physicsClientId=cid)


def test_rotation_error_against_scipy() -> None:
    """core.orientation's rotation vector and angle against scipy's Rotation (independent)."""
    from scipy.spatial.transform import Rotation

    from armbug.core.orientation import orientation_error_deg, rotation_error_world

    rng = np.random.default_rng(5)
    for _ in range(20):
        a, b = Rotation.random(random_state=rng), Rotation.random(random_state=rng)
        expected = (b * a.inv()).as_rotvec()
        got = rotation_error_world(a.as_quat(), b.as_quat())
        assert np.allclose(got, expected, atol=1e-7)
        assert orientation_error_deg(a.as_quat(), b.as_quat()) == pytest.approx(np.degrees(np.linalg.norm(expected)))


@pytest.mark.slow
def test_pose_target_reached_without_giving_up_clearance() -> None:
    """--target-orientation on the Panda: reached, final error <= 1 deg, every link still keeps
    the QP's clearance less 1 cm, and the orientation the record ends at is PyBullet's FK of q."""
    import dataclasses

    from armbug.trial import run_trial

    spec = named_robot("panda")
    target = np.array([1.0, 0.0, 0.0, 0.0])
    scenario = dataclasses.replace(make_scenario("seed", 4, spec), target_orientation=target)
    result = run_trial(scenario, controller="qp", sim="kinematic", robot="panda",
                       controller_params={"arm_clearance": 0.05})
    m = result.metrics
    assert result.status == "reached"
    assert m["final_orientation_error_deg"] <= 1.0
    assert m["min_clearance_arm"] >= 0.05 - 0.01
    cid = pb.connect(pb.DIRECT)
    try:
        from armbug.core.orientation import orientation_error_deg
        from armbug.robots.urdf_files import loadable_urdf

        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)
        for j, v in zip(spec.joint_indices, result.trajectory.q[-1]):
            pb.resetJointState(body, j, float(v), physicsClientId=cid)
        state = pb.getLinkState(body, spec.ee_link_index, computeForwardKinematics=True, physicsClientId=cid)
        assert np.allclose(state[4], result.trajectory.x[-1], atol=1e-6)
        assert orientation_error_deg(np.array(state[5]), target) == pytest.approx(m["final_orientation_error_deg"],
                                                                                abs=1e-6)
    finally:
        pb.disconnect(physicsClientId=cid)
    with pytest.raises(InputError, match="target_orientation"):
        run_trial(scenario, controller="dls", sim="kinematic", robot="panda")


def test_named_arms_are_the_data_files() -> None:
    """A fourth arm is one more robot_data/NAME.toml: the names come from the folder, and each file
    loads with a cited speed source and its self pairs (the parametrised tests above then cover it)."""
    from armbug.core import config
    from armbug.core.robot_spec import DATA_DIR

    files = sorted(name[:-len(".toml")] for name in os.listdir(DATA_DIR) if name.endswith(".toml"))
    assert list(NAMED_ARMS) == files
    assert set(files) <= set(config.ROBOT_NAMES)
    for name in files:
        spec = named_robot(name)
        assert spec.speed_source and spec.self_row_pairs_given is not None
