"""The clutter-hard suite: pure-numpy kinematics match PyBullet, capsules hold the fitted ones,
and every scenario's witness motion keeps the whole arm at the suite's clearance."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armbug.core import iiwa
from armbug.core.clutter_hard import HARD_ARM_CLEARANCE_M, HARD_D_MIN_M, clutter_hard_parts
from armbug.core.scenario import make_scenario
from armbug.robots import ArmSimulation
from armbug.robots.link_capsules import link_capsules


def test_forward_kinematics_matches_pybullet() -> None:
    sim = ArmSimulation([], "kinematic")
    rng = np.random.default_rng(3)
    try:
        for _ in range(10):
            q = rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD)
            sim.reset(q)
            for k, (rotation, position) in enumerate(iiwa.link_frames_world(q)):
                state = pb.getLinkState(sim.robot_id, k, computeForwardKinematics=True, physicsClientId=sim.client_id)
                assert np.allclose(position, state[4], atol=1e-6)
                assert np.allclose(rotation, np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3), atol=1e-6)
        capsules = link_capsules(sim.client_id, sim.robot_id)
    finally:
        sim.close()
    for ((a, b, r),), (big_a, big_b, big_r) in zip(capsules, iiwa.LINK_CAPSULES_M):
        assert max(np.linalg.norm(a - np.array(big_a)), np.linalg.norm(b - np.array(big_b))) + r <= big_r


def test_scenarios_are_valid_and_block_the_line() -> None:
    scenario = make_scenario("clutter-hard", 0)
    assert 4 <= len(scenario.obstacles) <= 8
    assert scenario.d_min == HARD_D_MIN_M
    assert min(o.segment_clearance_m(scenario.start, scenario.target) for o in scenario.obstacles) < scenario.d_min


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_witness_keeps_the_whole_arm_clear_in_pybullet(seed: int) -> None:
    """Solvable by construction: the witness motion, checked with PyBullet's meshes."""
    rng = np.random.default_rng(seed)
    start, target, obstacles, witness = clutter_hard_parts(rng)
    sim = ArmSimulation(obstacles, "kinematic")
    try:
        sim.reset(witness[0])
        assert np.allclose(sim.ee_position_world(), start, atol=1e-6)
        sim.reset(witness[-1])
        assert np.allclose(sim.ee_position_world(), target, atol=1e-6)
        for a, b in zip(witness[:-1], witness[1:]):
            for s in (0.0, 0.5):                       # the samples and half-way between them
                sim.reset(a + s * (b - a))
                links, _, distance, _, _ = sim.arm_proximity_arrays(0.2)
                assert np.all(distance[links >= 0] >= HARD_ARM_CLEARANCE_M)
                x = sim.ee_position_world()
                assert min(o.surface_distance_m(x) for o in obstacles) >= HARD_D_MIN_M
    finally:
        sim.close()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_free_radius_from_the_kd_tree_is_the_brute_force_minimum(seed: int) -> None:
    """The KD-tree pruned free radius equals the minimum over every witness point, exactly,
    for centres near the witness (where the pruning matters) and far from it."""
    from armbug.core import clutter_hard as ch

    rng = np.random.default_rng(seed)
    q_s, q_t = (np.clip(iiwa.HOME_Q_RAD + rng.uniform(-ch.HOME_SPAN_RAD, ch.HOME_SPAN_RAD), iiwa.JOINT_LOWER_RAD,
                        iiwa.JOINT_UPPER_RAD) for _ in range(2))
    sweep = ch._sweep_points(ch._witness(q_s, 0.5 * (q_s + q_t), q_t)[:40])
    near_arm = sweep.points[rng.integers(len(sweep.points))] + rng.normal(0.0, 0.1, 3)
    for center in (near_arm, rng.uniform(-1.0, 1.0, 3)):
        brute = min(float(np.min(np.linalg.norm(sweep.points - center, axis=1) - sweep.need)),
                    float(np.min(np.linalg.norm(sweep.ee - center, axis=1))) - HARD_D_MIN_M - ch.WITNESS_MARGIN_M)
        assert ch._free_radius_m(center, sweep, HARD_D_MIN_M) == brute
