"""The Avoider's self-clearance rows (avoider.self_meshes: coal's convex hulls of the URDF's
collision meshes, no PyBullet) against PyBullet's own link meshes.

Independent of armbug's simulation: the distances are compared with `getClosestPoints` in a
fresh PyBullet client that loads the URDF here; the screened rows with every pair measured;
and a reach where the wrist touched without the rows is judged by the trial's mesh metric
(robots.self_collision, PyBullet) on the Avoider's recorded joints."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from armbug.avoider import Avoider
from armbug.core.robot_spec import named_robot

CONFIGURATIONS = 4
"""Random configurations inside the joint limits per comparison (seeded)."""
DISTANCE_TOLERANCE_M = 2e-4
"""coal's hull distance less both margins against PyBullet's (measured: within 3e-5 m)."""


GJK_TOLERANCE_M = 1e-5
"""The same pair measured after a different previous call (coal warm-starts GJK): within this [m]."""


def _random_q(rng: np.random.Generator) -> np.ndarray:
    spec = named_robot("iiwa")
    return rng.uniform(spec.joint_lower_rad, spec.joint_upper_rad)


def test_self_rows_match_pybullets_closest_points_on_the_meshes() -> None:
    av = Avoider(controller="qp")
    spec = av.robot.spec
    arm = av.arm
    arm.self_rows(0.0)                                           # builds the meshes
    meshes = arm._self_meshes
    assert meshes is not None and meshes.link_pairs == list(spec.self_row_pairs)
    client = pb.connect(pb.DIRECT)
    try:
        robot = pb.loadURDF(av.robot.urdf_path, useFixedBase=True, physicsClientId=client)
        rng = np.random.default_rng(11)
        compared = 0
        for _ in range(CONFIGURATIONS):
            q = _random_q(rng)
            for j, v in zip(spec.joint_indices, q):
                pb.resetJointState(robot, j, float(v), physicsClientId=client)
            arm.update(q)
            meshes.update_placements(arm.model, arm.data)
            for i, (a, b) in enumerate(meshes.link_pairs):
                row = meshes.row(i, np.inf)
                assert row is not None
                found = pb.getClosestPoints(robot, robot, 10.0, a, b, physicsClientId=client)
                nearest = min(found, key=lambda c: c[8])
                assert row[2] == pytest.approx(nearest[8], abs=DISTANCE_TOLERANCE_M), (a, b)
                normal = np.array(row[9:12])
                assert np.linalg.norm(normal) == pytest.approx(1.0)
                if nearest[8] > 0.005:                           # apart: both normals point b -> a
                    assert normal @ np.array(nearest[7]) > 0.95, (a, b)
                    gap = np.array(row[3:6]) - np.array(row[6:9])
                    np.testing.assert_allclose(gap, row[2] * normal, atol=1e-6)
                compared += 1
        assert compared == CONFIGURATIONS * len(spec.self_row_pairs)
    finally:
        pb.disconnect(client)


def test_the_capsule_screen_drops_no_row() -> None:
    """Screened rows (a pair's meshes measured only when its capsules come near) equal every pair
    measured (the same pairs; distances within GJK's tolerance, which its warm start from the
    last call moves), at configurations where some pairs are near and some far."""
    av = Avoider(controller="qp")
    arm = av.arm
    within_m = av.controller.self_radius_m()
    arm.self_rows(within_m)
    meshes = arm._self_meshes
    assert meshes is not None
    rng = np.random.default_rng(3)
    kept = 0
    for _ in range(2 * CONFIGURATIONS):
        arm.update(_random_q(rng))
        screened = arm.self_rows(within_m)
        meshes.update_placements(arm.model, arm.data)
        every = [r for r in (meshes.row(i, within_m) for i in range(len(meshes.link_pairs))) if r is not None]
        assert [r[:2] for r in screened] == [r[:2] for r in every]
        np.testing.assert_allclose([r[2] for r in screened], [r[2] for r in every], atol=GJK_TOLERANCE_M)
        kept += len(every)
    wide = arm.self_rows(10.0)                                   # every pair within 10 m: none screened out
    assert len(wide) == len(meshes.link_pairs)


@pytest.mark.slow
def test_the_avoider_keeps_the_wrist_apart_where_it_touched_without_rows() -> None:
    """clutter 2, go-to-goal / qp, arm clearance 5 cm (tests/test_self_pairs.py's trial): without
    the self rows the Avoider's wrist (links 5 and 7) touches; with them (the default) it keeps the
    arm's 1 cm, both judged on PyBullet's meshes over the Avoider's own joints."""
    from armbug.core.scenario import clutter_scenario
    from armbug.robots.iiwa import ArmSimulation
    from armbug.robots.self_collision import min_self_clearance_m

    scenario = clutter_scenario(2)
    steps = 1200                                                 # 5 s at 240 Hz

    def recorded_q(on: bool) -> np.ndarray:
        av = Avoider(planner="go-to-goal", controller="qp", d_min=scenario.d_min, arm_clearance=0.05,
                     controller_params={"self_collision": on})
        av.reset(scenario.target, scenario.obstacles, np.zeros(av.num_joints))
        q = av.solve_ik(scenario.start)
        rows = [q]
        for _ in range(steps):
            out = av.step(q)
            if out.status is not None:
                break
            q = q + out.qd * av.dt
            rows.append(q)
        return np.array(rows)

    sim = ArmSimulation([], "kinematic")
    try:
        assert min_self_clearance_m(sim, recorded_q(False)) < 0.0
        assert min_self_clearance_m(sim, recorded_q(True)) >= named_robot("iiwa").self_clearance_m - 1e-3
    finally:
        sim.close()
