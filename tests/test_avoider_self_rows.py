"""The Avoider's self-clearance rows (avoider.self_meshes: coal's convex hulls of the URDF's
collision meshes, no PyBullet) against PyBullet's own link meshes.

Independent of armbug's simulation: the distances are compared with `getClosestPoints` in a
fresh PyBullet client that loads the URDF here; the rows the motion bound lets through with every
pair measured;
and a reach where the wrist touched without the rows is judged by the trial's mesh metric
(robots.self_collision, PyBullet) on the Avoider's recorded joints."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from armbug.avoider import Avoider
from armbug.avoider.self_meshes import SelfMeshes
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


WALK_STEPS = 300
"""Configurations of the random walk through the joint range that checks the motion bound."""
WALK_STEP_RAD = 0.05
"""Largest per-joint step of the walk [rad] (a few control periods' motion; some steps jump)."""
WIDE_RADIUS_M = 0.15
"""Every other step asks the pairs within this [m]: more pairs cross it."""


def test_the_motion_bound_drops_no_row() -> None:
    """Rows with the motion bound (a pair measured only when its distance, at least the last
    measured one less lever x joint motion, may be within the radius) equal every pair measured
    on a second arm at every configuration of a random walk, at two radii (the QP's and 15 cm,
    so that pairs cross the radius both ways), and the bound skipped measurements even at this
    pace (~10x a control period's joint motion)."""
    rng = np.random.default_rng(5)
    spec = named_robot("iiwa")
    screened_arm = Avoider(controller="qp").arm
    every_arm = Avoider(controller="qp").arm
    every_arm.self_rows(0.0)
    meshes = every_arm._self_meshes
    assert meshes is not None
    calls = []
    original = SelfMeshes.row

    def counted(self: SelfMeshes, i: int, within_m: float) -> tuple[float, ...] | None:
        calls.append(self is screened_arm._self_meshes)
        return original(self, i, within_m)

    q = _random_q(rng)
    crossed = set()
    SelfMeshes.row = counted                                     # type: ignore[method-assign]
    try:
        for step in range(WALK_STEPS):
            jump = step % 50 == 49
            q = np.clip(q + rng.uniform(-1.0, 1.0, q.size) * (1.0 if jump else WALK_STEP_RAD),
                        spec.joint_lower_rad, spec.joint_upper_rad)
            within_m = WIDE_RADIUS_M if step % 2 else 0.03
            screened_arm.update(q)
            every_arm.update(q)
            screened = screened_arm.self_rows(within_m)
            every_arm.self_rows(0.0)                             # (keeps its own bookkeeping apart)
            meshes.update_placements(every_arm.model, every_arm.data)
            every = [r for r in (meshes.row(i, within_m) for i in range(len(meshes.link_pairs))) if r is not None]
            assert [r[:2] for r in screened] == [r[:2] for r in every], step
            np.testing.assert_allclose([r[2] for r in screened], [r[2] for r in every], atol=GJK_TOLERANCE_M)
            crossed |= {r[:2] for r in every}
    finally:
        SelfMeshes.row = original                                # type: ignore[method-assign]
    measured = sum(calls)
    assert len(crossed) >= 3                                     # several pairs came within a radius
    assert measured < 0.75 * WALK_STEPS * len(meshes.link_pairs)  # the bound skipped some, at this pace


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
