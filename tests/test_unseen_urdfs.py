"""Any serial URDF as users ship them (docs/results/arms.md, "Unseen URDFs"): `package://` meshes
whose package folder is named otherwise, missing meshes, links that touch by design at home.

Small synthetic URDFs written by each test; checked against PyBullet loading the file armbug
hands it, and against the geometry written out here."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

from armbug.core.errors import InputError
from armbug.core.robot_spec import urdf_robot
from armbug.core.urdf import read_urdf

TETRA = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.2]])


def _write_stl(path: Path) -> None:
    """A binary STL of the tetrahedron TETRA [m]."""
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = bytearray(80) + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0.0, 0.0, 0.0)
        for k in face:
            data += struct.pack("<3f", *TETRA[k])
        data += struct.pack("<H", 0)
    path.write_bytes(bytes(data))


def _arm(mesh_uri: str, wrist_gap_m: float = 0.0) -> str:
    """Four revolute joints; links l1 and l3 each carry a 0.1 m box whose centres sit
    `wrist_gap_m` + 0.1 m apart at q = 0 (touching at gap 0), l2 the mesh."""
    box = '<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>'
    joints = "".join(
        f'<joint name="j{k}" type="revolute"><parent link="l{k - 1}"/><child link="l{k}"/>'
        f'<origin xyz="0 0 {z}"/><axis xyz="0 {k % 2} {1 - k % 2}"/>'
        f'<limit lower="-2" upper="2" effort="10" velocity="1"/></joint>'
        for k, z in ((1, 0.1), (2, 0.0), (3, 0.1 + wrist_gap_m), (4, 0.0)))
    return (f'<robot name="w"><link name="l0"/><link name="l1">{box}</link>'
            f'<link name="l2"><collision><geometry><mesh filename="{mesh_uri}"/></geometry></collision></link>'
            f'<link name="l3">{box}</link><link name="l4"/>{joints}</robot>')


def test_package_mesh_in_a_folder_named_otherwise_loads(tmp_path: Path) -> None:
    """`package://arm_support/meshes/x.stl` with the URDF in arm_description/urdf/ and the mesh in
    arm_description/meshes/ (as ROS description packages ship): read, and the copy PyBullet
    loads carries the mesh (its AABB spans the tetrahedron's 0.2 m)."""
    (tmp_path / "arm_description" / "urdf").mkdir(parents=True)
    (tmp_path / "arm_description" / "meshes").mkdir()
    _write_stl(tmp_path / "arm_description" / "meshes" / "x.stl")
    urdf = tmp_path / "arm_description" / "urdf" / "arm.urdf"
    urdf.write_text(_arm("package://arm_support/meshes/x.stl", wrist_gap_m=0.05))
    arm = read_urdf(str(urdf), "l4")
    assert arm.collisions["l2"][0].mesh_file == str(tmp_path / "arm_description" / "meshes" / "x.stl")
    from armbug.robots.urdf_files import loadable_urdf

    loaded = loadable_urdf(urdf_robot(str(urdf), "l4"))
    assert loaded != str(urdf) and "package://" not in Path(loaded).read_text()
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loaded, useFixedBase=True, physicsClientId=cid)
        low, high = pb.getAABB(body, 1, physicsClientId=cid)
        assert high[2] - low[2] == pytest.approx(0.2, abs=0.03)
    finally:
        pb.disconnect(physicsClientId=cid)


def test_missing_collision_mesh_is_input_error(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(_arm("package://nowhere/meshes/gone.stl"))
    with pytest.raises(InputError, match="collision mesh .*gone.stl.* not found") as info:
        read_urdf(str(urdf), "l4")
    assert info.value.field == "urdf"


def test_links_touching_at_home_leave_the_self_checks(tmp_path: Path) -> None:
    """l1 and l3 touch at home (boxes face to face): that pair, and only pairs near at home,
    leave the self checks; 20 cm apart, they stay in."""
    _write_stl(tmp_path / "x.stl")
    touching = tmp_path / "touch.urdf"
    touching.write_text(_arm("x.stl", wrist_gap_m=0.0))
    apart = tmp_path / "apart.urdf"
    apart.write_text(_arm("x.stl", wrist_gap_m=0.2))
    spec = urdf_robot(str(touching), "l4")
    assert (0, 2) in spec.self_pairs_excluded and (0, 2) not in spec.self_link_pairs
    assert urdf_robot(str(apart), "l4").self_pairs_excluded == ()
    assert (0, 2) in urdf_robot(str(apart), "l4").self_link_pairs


def test_dynamic_sim_runs_an_arm_whose_urdf_gives_no_efforts(tmp_path: Path) -> None:
    """effort="0" on every joint (ROS-Industrial's URDFs): the velocity motors still get one force
    per joint, and a commanded joint speed moves the arm in the dynamic simulation."""
    _write_stl(tmp_path / "x.stl")
    urdf = tmp_path / "noeffort.urdf"
    urdf.write_text(_arm("x.stl", wrist_gap_m=0.2).replace('effort="10"', 'effort="0"'))
    spec = urdf_robot(str(urdf), "l4")
    assert spec.motor_force_n_m is not None and spec.motor_force_n_m.shape == (4,)
    from armbug.robots.iiwa import ArmSimulation

    sim = ArmSimulation([], mode="dynamic", spec=spec)
    try:
        sim.reset(np.zeros(4))
        for _ in range(24):
            sim.step(np.array([0.5, 0.0, 0.0, 0.0]))
        assert float(sim.joint_positions_rad()[0]) == pytest.approx(0.05, abs=0.01)
    finally:
        sim.close()


FACING_Y = """<robot name="facing"><link name="base"/><link name="turret"/><link name="upper"/><link name="fore">
<collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.04 0.04"/></geometry></collision></link><link name="tip"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="turret"/><origin xyz="0 0 0.3" rpy="0 0 1.5708"/>
<axis xyz="0 0 1"/><limit lower="-0.8" upper="0.8" effort="10" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="turret"/><child link="upper"/><axis xyz="0 1 0"/>
<limit lower="-0.3" upper="1.5" effort="10" velocity="1"/></joint>
<joint name="j3" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
<limit lower="-2.5" upper="2.5" effort="10" velocity="1"/></joint>
<joint name="tipj" type="fixed"><parent link="fore"/><child link="tip"/><origin xyz="0.3 0 0"/></joint></robot>"""


def test_suites_face_and_centre_on_a_plain_urdfs_workspace(tmp_path: Path) -> None:
    """An arm facing +y at home whose shoulder turns only +-0.8 rad and mostly down: the seed
    suite turns to +y (the iiwa's face -x at its home) and drops to the arm's sampled workspace,
    and every start and target is then reachable (PyBullet IK on the arm itself)."""
    urdf = tmp_path / "facing.urdf"
    urdf.write_text(FACING_Y)
    spec = urdf_robot(str(urdf), "tip")
    assert spec.workspace_yaw_rad == pytest.approx(-0.5 * np.pi, abs=1e-3)
    assert spec.workspace_anchor_m is not None and spec.workspace_anchor_m[2] < spec.shoulder_world_m[2]
    from armbug.core.scenario import make_scenario
    from armbug.robots.iiwa import ArmSimulation
    from armbug.robots.ik import solve_position_ik

    sim = ArmSimulation([], mode="kinematic", spec=spec)
    try:
        for seed in range(3):
            scenario = make_scenario("seed", seed, spec)
            for point in (scenario.start, scenario.target):
                assert point[1] > 0.0
                solve_position_ik(sim, point)
    finally:
        sim.close()


def test_visual_only_urdf_is_checked_on_its_visuals_and_bare_one_refused(tmp_path: Path) -> None:
    """No <collision> anywhere (Robotics Toolbox's PUMA 560, AL5D): the visuals stand in, in core and
    in the file PyBullet loads (link l1's AABB is its 0.1 m box); no geometry at all: refused."""
    visual = tmp_path / "visual.urdf"
    visual.write_text(_arm("x.stl", wrist_gap_m=0.2).replace("collision>", "visual>"))
    _write_stl(tmp_path / "x.stl")
    spec = urdf_robot(str(visual), "l4")
    assert read_urdf(str(visual), "l4").collisions["l1"][0].kind == "box"
    from armbug.robots.urdf_files import loadable_urdf

    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)
        low, high = pb.getAABB(body, 0, physicsClientId=cid)
        assert high[0] - low[0] == pytest.approx(0.1, abs=0.02)
    finally:
        pb.disconnect(physicsClientId=cid)
    bare = tmp_path / "bare.urdf"
    bare.write_text(FACING_Y.replace('<collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.04 0.04"/>'
                                     '</geometry></collision>', ""))
    with pytest.raises(InputError, match="no link the arm's joints move has") as info:
        urdf_robot(str(bare), "tip")
    assert info.value.field == "urdf"


def _three(j2: str = 'type="revolute"', limit2: str = 'lower="-2" upper="2"', axis2: str = "0 1 0",
           extra: str = "", mesh: str = "") -> str:
    """Three revolute joints, box links (or `mesh` on l1), with joint 2's type, limits and axis given."""
    geometry = f'<mesh filename="{mesh}"/>' if mesh else '<box size="0.05 0.05 0.2"/>'
    box = f"<collision><geometry>{geometry}</geometry></collision>"
    return (f'<robot name="h"><link name="base"/><link name="l1">{box}</link><link name="l2">{box}</link>'
            f'<link name="l3">{box}</link><link name="tip"/>'
            '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>'
            '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>'
            f'<joint name="j2" {j2}><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/>'
            f'<axis xyz="{axis2}"/><limit {limit2} effort="10" velocity="1"/></joint>'
            '<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.3"/>'
            '<axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="10" velocity="1"/></joint>'
            f'<joint name="jt" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0 0 0.3"/></joint>'
            f'{extra}</robot>')


@pytest.mark.parametrize(("text", "problem"), [
    (_three(extra='<joint name="jx" type="fixed"><parent link="tip"/><child link="tip"/></joint>'), "to itself"),
    (_three(extra='<link name="o"/><joint name="jg" type="fixed"><parent link="ghost"/><child link="o"/></joint>'),
     "'ghost' is not a link"),
    (_three().replace('<link name="tip"/>', '<link name="tip"/><link name="l2"/>'), "two links are named 'l2'"),
    (_three(extra='<link name="a"/><link name="b"/><joint name="ja" type="fixed"><parent link="a"/><child link="b"/>'
                  '</joint><joint name="jb" type="fixed"><parent link="b"/><child link="a"/></joint>'),
     "not connected to the root"),
    (_three(extra='<joint name="jd" type="fixed"><parent link="base"/><child link="l3"/></joint>'), "child of two"),
    (_three(axis2="0 0 0"), "zero axis"),
    (_three(limit2='lower="0.5" upper="0.5"'), "no range"),
    (_three(mesh="arm.dae"), "not an STL or OBJ"),
])
def test_hostile_trees_are_input_errors(tmp_path: Path, text: str, problem: str) -> None:
    """Loops, strays, twins, zero axes, locked chain joints and unread mesh formats: one InputError
    naming the URDF (before: a RecursionError, PyBullet's 'Cannot load URDF', a hang, a segfault)."""
    (tmp_path / "arm.dae").write_text("<COLLADA/>")
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text)
    with pytest.raises(InputError, match=problem) as info:
        read_urdf(str(urdf), "tip")
    assert info.value.field == "urdf"


def test_continuous_joint_and_box_links_reach_pinocchio_and_the_capsules(tmp_path: Path) -> None:
    """A continuous chain joint loads as one configuration number per joint (Pinocchio's nq: before,
    4 for 3 joints), and box-only links get capsules (before: getMeshData's empty answer crashed)."""
    import pinocchio as pin

    from armbug.robots.link_capsules import link_capsules
    from armbug.robots.urdf_files import loadable_urdf

    urdf = tmp_path / "cont.urdf"
    urdf.write_text(_three(j2='type="continuous"', limit2=""))
    spec = urdf_robot(str(urdf), "tip")
    assert np.allclose(spec.joint_upper_rad[1], np.pi)
    assert pin.buildModelFromUrdf(loadable_urdf(spec)).nq == spec.num_joints == 3
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)
        capsules = link_capsules(cid, body, spec)
        assert all(len(capsules[k]) == 1 for k in range(3))
        assert capsules[0][0][2] >= 0.5 * np.hypot(0.05, 0.05)              # holds the 5 cm box's cross-section
    finally:
        pb.disconnect(physicsClientId=cid)


def test_a_named_arms_file_given_as_urdf_is_not_named_as_that_arm() -> None:
    """pybullet_data's panda.urdf with --ee-link panda_link8 has the URDF's limits and another EE:
    result.json's robot name must not say it is the named Panda."""
    import pybullet_data

    spec = urdf_robot(str(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"), "panda_link8")
    assert spec.record() == {"name": "panda-urdf", "urdf": "franka_panda/panda.urdf", "ee_link": "panda_link8",
                             "dof": 7}


def test_link_order_is_pybullets_with_a_branch_at_the_root(tmp_path: Path) -> None:
    """A fixed side link off the root declared after the chain (ROS-Industrial's `base`): core's
    link order is PyBullet's depth-first one (the IRB140 ran into a RuntimeError with a
    breadth-first walk)."""
    urdf = tmp_path / "branch.urdf"
    text = _three(extra='<link name="side"/><joint name="js" type="fixed"><parent link="base"/><child link="side"/>'
                        '</joint>')
    urdf.write_text(text)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=cid)
        names = [pb.getJointInfo(body, k, physicsClientId=cid)[12].decode() for k in
                 range(pb.getNumJoints(body, physicsClientId=cid))]
    finally:
        pb.disconnect(physicsClientId=cid)
    assert read_urdf(str(urdf), "tip").link_names == tuple(names) == ("l1", "l2", "l3", "tip", "side")
