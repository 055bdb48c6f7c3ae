"""armbug.sim and armbug.ik: Jacobians against finite differences, IK, proximities, stepping."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

import armbug
from armbug.core import iiwa
from armbug.core.obstacles import PointObstacle
from armbug.robots import ArmSimulation, PointSimulation, ik
from armbug.robots.ik import IK_TOLERANCE_M, solve_position_ik

FD_STEP_RAD = 1e-3        # PyBullet positions are float32: smaller steps only measure noise
FD_TOL = 1e-4


def _random_qs(n, seed=0, shrink=0.8):
    rng = np.random.default_rng(seed)
    return [rng.uniform(shrink * iiwa.JOINT_LOWER_RAD, shrink * iiwa.JOINT_UPPER_RAD) for _ in range(n)]


def _central_difference(f, q):
    cols = []
    for i in range(iiwa.NUM_JOINTS):
        dq = np.zeros(iiwa.NUM_JOINTS)
        dq[i] = FD_STEP_RAD
        cols.append((f(q + dq) - f(q - dq)) / (2 * FD_STEP_RAD))
    return np.stack(cols, axis=1)                                          # (3, 7)


def _link_point_world(sim, link, p_in_link, q):
    sim.reset(q)
    state = pb.getLinkState(sim.robot_id, link, computeForwardKinematics=True, physicsClientId=sim.client_id)
    rot = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)  # URDF link frame
    return np.array(state[4]) + rot @ np.asarray(p_in_link)


@pytest.mark.parametrize("q", _random_qs(4, seed=1), ids=lambda q: "q")
def test_ee_jacobian_matches_finite_differences(kin_sim, q):
    kin_sim.reset(q)
    jac = kin_sim.ee_jacobian_world()
    assert jac.shape == (3, 7)
    fd = _central_difference(kin_sim.forward_position_world, q)
    np.testing.assert_allclose(jac, fd, atol=FD_TOL)


def test_ee_is_link_6_frame_origin(home_sim):
    x = home_sim.ee_position_world()
    np.testing.assert_allclose(x, _link_point_world(home_sim, iiwa.EE_LINK_INDEX, [0, 0, 0], iiwa.HOME_Q_RAD),
                               atol=1e-12)


@pytest.mark.parametrize("link, point", [(4, [0.0, 0.0, 0.1]), (2, [0.05, -0.02, 0.08]), (6, [0.0, 0.0, 0.05])])
def test_point_jacobian_uses_the_link_urdf_frame(kin_sim, link, point):
    """calculateJacobian's localPosition: a point in the link's URDF frame (not its centre of mass
    frame -- the iiwa's links have non-zero inertial offsets, so the two differ)."""
    for q in _random_qs(2, seed=link):
        kin_sim.reset(q)
        jac = kin_sim.point_jacobian_world(link, point)
        fd = _central_difference(lambda qq, link=link, point=point: _link_point_world(kin_sim, link, point, qq), q)
        np.testing.assert_allclose(jac, fd, atol=FD_TOL)
    inertial_offset = pb.getDynamicsInfo(kin_sim.robot_id, link, physicsClientId=kin_sim.client_id)[3]
    assert np.linalg.norm(inertial_offset) > 0.01


@pytest.mark.parametrize("suite, seed", [("seed", 0), ("seed", 1), ("seed", 2), ("wide", 0), ("wide", 1)])
def test_ik_reaches_start_and_target(kin_sim, suite, seed):
    sc = armbug.make_scenario(suite, seed)
    for point in (sc.start, sc.target):
        q = solve_position_ik(kin_sim, point)
        assert q.shape == (7,)
        assert np.all(q >= iiwa.JOINT_LOWER_RAD) and np.all(q <= iiwa.JOINT_UPPER_RAD)
        residual = np.linalg.norm(kin_sim.forward_position_world(q) - point)
        assert residual <= 1e-4


def test_ik_restarts_where_the_home_and_pybullet_seeds_miss(kin_sim, monkeypatch):
    """clutter-hard 22's start: both first seeds stop at a 2.6 mm residual (without restarts:
    UnreachableError), a restart from inside the limits reaches it."""
    point = np.array([-0.3389535167614442, -0.15821516585825007, 0.45235171121203444])
    with monkeypatch.context() as patch:
        patch.setattr(ik, "IK_RESTARTS", 0)
        with pytest.raises(armbug.UnreachableError):
            solve_position_ik(kin_sim, point, "start")
    q = solve_position_ik(kin_sim, point, "start")
    assert np.all(q >= iiwa.JOINT_LOWER_RAD) and np.all(q <= iiwa.JOINT_UPPER_RAD)
    assert np.linalg.norm(kin_sim.forward_position_world(q) - point) <= IK_TOLERANCE_M


def test_ik_unreachable_target_raises(kin_sim):
    with pytest.raises(armbug.UnreachableError) as info:
        solve_position_ik(kin_sim, np.array([2.0, 0.0, 0.5]))
    assert info.value.field == "target"
    assert isinstance(info.value, armbug.InputError)


def test_ik_corner_of_the_wide_region_is_reachable(kin_sim):
    """[-0.4, 0.45, 0.85] is a corner of the `wide` suite's region; plain Newton steps reach it
    (next test), so the IK must too (its null-space pull once left a ~0.1 mm residual floor)."""
    point = np.array([-0.4, 0.45, 0.85])
    q = solve_position_ik(kin_sim, point)            # UnreachableError here is the failure
    assert np.all(q >= iiwa.JOINT_LOWER_RAD) and np.all(q <= iiwa.JOINT_UPPER_RAD)
    assert np.linalg.norm(kin_sim.forward_position_world(q) - point) <= IK_TOLERANCE_M


def test_the_wide_corner_really_is_reachable(kin_sim):
    """Support for the test above: undamped Newton from a nearby configuration converges."""
    point = np.array([-0.4, 0.45, 0.85])
    q = solve_position_ik(kin_sim, np.array([-0.4, 0.44, 0.84]))
    for _ in range(30):
        kin_sim.reset(q)
        q = q + np.linalg.pinv(kin_sim.ee_jacobian_world()) @ (point - kin_sim.ee_position_world())
    assert np.linalg.norm(kin_sim.forward_position_world(q) - point) < 1e-6
    assert np.all(np.abs(q) < iiwa.JOINT_UPPER_RAD - 0.05)


# -- proximities --------------------------------------------------------------------------------

def _min_distance(center):
    with ArmSimulation([PointObstacle(np.asarray(center, dtype=float))], mode="kinematic") as sim:
        prox = sim.arm_proximities()
        return min(p.distance_m for p in prox), prox


def test_proximities_cover_every_link_and_match_their_witness_points():
    d, prox = _min_distance([0.5, 0.0, 0.5])
    assert sorted(p.link_index for p in prox) == list(range(-1, 7))
    for p in prox:
        assert p.obstacle_index == 0
        assert p.distance_m > 0.4                     # clear of every link: the witness point is well defined
        # distance from the point obstacle to the link's witness point
        assert np.linalg.norm(p.point_on_link_world - [0.5, 0.0, 0.5]) == pytest.approx(p.distance_m, abs=1e-4)


def test_proximity_far_obstacle_is_farther_than_near_one(home_sim):
    ee = home_sim.ee_position_world()
    near, _ = _min_distance(ee + [0.0, 0.1, 0.0])
    far, _ = _min_distance(ee + [0.0, 0.6, 0.0])
    assert 0.0 < near < far
    assert near <= 0.1 + 1e-6                        # no farther than the EE point itself (on link 6)


@pytest.mark.parametrize("link", range(7))
def test_point_obstacle_at_a_link_origin_touches(home_sim, link):
    origin = _link_point_world(home_sim, link, [0, 0, 0], iiwa.HOME_Q_RAD)
    d, prox = _min_distance(origin)
    assert d <= 0.0
    # ... and it is that link (not only a neighbour sharing the joint) that reports the touch
    (own,) = [p for p in prox if p.link_index == link]
    assert own.distance_m <= 0.0


# -- stepping -----------------------------------------------------------------------------------

QD_CMD = np.array([0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])


def test_kinematic_step_is_exactly_q_plus_qd_dt(home_sim):
    q = iiwa.HOME_Q_RAD.copy()
    for _ in range(5):
        home_sim.step(QD_CMD)
        q = q + QD_CMD * home_sim.timestep_s
        assert np.array_equal(home_sim.joint_positions_rad(), q)
        assert np.array_equal(home_sim.joint_velocities_rad_s(), QD_CMD)
    states = pb.getJointStates(home_sim.robot_id, list(range(7)), physicsClientId=home_sim.client_id)
    np.testing.assert_array_equal([s[0] for s in states], q)          # PyBullet agrees
    np.testing.assert_allclose(home_sim.ee_position_world(), home_sim.forward_position_world(q), atol=1e-12)


def test_dynamic_mode_tracks_a_small_joint_velocity():
    with ArmSimulation([], mode="dynamic") as sim:
        q0 = sim.joint_positions_rad()
        steps = 10
        for _ in range(steps):
            sim.step(QD_CMD)
        np.testing.assert_allclose(sim.joint_velocities_rad_s(), QD_CMD, atol=2e-3)
        np.testing.assert_allclose(sim.joint_positions_rad(), q0 + QD_CMD * steps * sim.timestep_s, atol=1e-4)
        assert sim.time_s == pytest.approx(steps / 240.0)


def test_each_simulation_owns_its_client():
    a = ArmSimulation([], mode="kinematic")
    b = ArmSimulation([], mode="kinematic")
    try:
        assert a.client_id != b.client_id
        a.step(QD_CMD)
        assert np.array_equal(b.joint_positions_rad(), iiwa.HOME_Q_RAD)
    finally:
        a.close()
        b.close()
    assert a.client_id == -1


def test_point_simulation_integrates_velocity():
    sim = PointSimulation([PointObstacle(np.zeros(3), velocity_world=np.array([0.0, 0.0, 1.0]))], np.ones(3))
    sim.step(np.array([0.24, 0.0, -0.48]))
    np.testing.assert_allclose(sim.ee_position_world(), [1.001, 1.0, 0.998])
    np.testing.assert_allclose(sim.obstacles[0].center_world, [0.0, 0.0, 1.0 / 240.0])
    assert sim.joint_positions_rad().shape == (0,)
    assert sim.arm_proximities() == []


def test_unknown_arm_mode_is_bad_input():
    with pytest.raises(armbug.InputError, match="sim"):
        ArmSimulation([], mode="teleport")


def test_batched_point_jacobians_match_pybullets_per_link_jacobian(kin_sim):
    """point_jacobians_at_world derives every link point's Jacobian from the EE's linear and
    angular Jacobians; PyBullet's calculateJacobian per link (point in the link frame) agrees."""
    import pybullet as pb

    rng = np.random.default_rng(5)
    q = iiwa.HOME_Q_RAD + rng.uniform(-0.5, 0.5, iiwa.NUM_JOINTS)
    kin_sim.reset(q)
    links = np.arange(iiwa.NUM_JOINTS)
    offsets = rng.uniform(-0.1, 0.1, (iiwa.NUM_JOINTS, 3))              # in each link's frame
    points_world = []
    for link, off in zip(links, offsets):
        pos, orn = pb.getLinkState(kin_sim.robot_id, int(link), computeForwardKinematics=True,
                                   physicsClientId=kin_sim.client_id)[4:6]
        rot = np.reshape(pb.getMatrixFromQuaternion(orn), (3, 3))
        points_world.append(np.array(pos) + rot @ off)
    batched = kin_sim.point_jacobians_at_world(links, np.array(points_world))
    for link, off, jac in zip(links, offsets, batched):
        np.testing.assert_allclose(jac, kin_sim.point_jacobian_world(int(link), off), atol=1e-6)


@pytest.mark.parametrize("options", [{"sim": "dynamic"}, {"sim": "kinematic", "controller": "qp"},
                                     {"sim": "dynamic", "actuation": "torque"}])
def test_a_reused_world_gives_the_same_trial_as_a_new_one(options):
    """The second trial of seed 1 runs in a world the seed-0 trial handed back (robots.iiwa.
    IdleWorlds): its record is identical, bit for bit, to the first one's in a new world."""
    from armbug.robots.iiwa import IDLE_WORLDS

    IDLE_WORLDS._idle.clear()                                   # start from new worlds
    first = armbug.run_trial(armbug.seed_scenario(1), max_time=1.5, **options).trajectory
    assert sum(len(w) for w in IDLE_WORLDS._idle.values()) == 1  # handed back ...
    armbug.run_trial(armbug.seed_scenario(0), max_time=1.5, **options)
    again = armbug.run_trial(armbug.seed_scenario(1), max_time=1.5, **options).trajectory
    assert sum(len(w) for w in IDLE_WORLDS._idle.values()) == 1  # ... and taken again, not rebuilt
    for name in ("t", "q", "qd", "x", "d_arm", "tau"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name), err_msg=name)
