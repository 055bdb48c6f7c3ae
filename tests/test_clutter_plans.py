"""Issue 24: fallback plans checked on link hulls, timed within the limits, tracked through the QP, re-checked.

Independent computations: PyBullet's mesh distances in a fresh client (hull model, replays),
dense sampling of the time law against the limits, finite differences of the recorded EE path.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from armbug.core import iiwa
from armbug.core.obstacles import BoxObstacle, SphereObstacle
from armbug.core.scenario import Scenario, make_scenario
from armbug.robots import ArmSimulation
from armbug.robots.dynamics import urdf_file_path
from armbug.robots.hull_distances import HULL_EXCESS_M, HullArm
from armbug.robots.hull_margins import HullMargins
from armbug.supervisors import arm_aware
from armbug.supervisors.clearance import ArmClearanceChecker
from armbug.supervisors.ee_line import candidate_polylines, follow_polyline
from armbug.supervisors.ee_points import EePoints
from armbug.supervisors.ompl_fallback import plan_joint_path
from armbug.supervisors.plan_tracking import PlanTracker, PlanValidity, predicted
from armbug.supervisors.smoothing import ee_length_m, ee_smooth, random_ee_shortcut, round_corners
from armbug.supervisors.time_law import LIMIT_FRACTION, time_plan
from armbug.trial import run_trial

pytest.importorskip("ompl")
pytest.importorskip("toppra")
pytest.importorskip("pinocchio")

D_M = 0.05
"""The arm clearance of the issue's bars [m]."""
BAR_M = D_M - 0.01
"""Every link keeps at least this [m] (D - 1 cm)."""


def _mesh_min_per_link(sim: ArmSimulation, q: np.ndarray, within_m: float) -> np.ndarray:
    sim.reset(q)
    links, _, distance, _, _ = sim.arm_proximity_arrays(within_m)
    out = np.full(7, np.inf)
    for link, d in zip(links.tolist(), distance.tolist()):
        if link >= 0:
            out[link] = min(out[link], d)
    return out


def test_link_hulls_agree_with_pybullet_meshes_within_the_stated_excess() -> None:
    """coal's hull distance is never below PyBullet's mesh distance and at most HULL_EXCESS_M
    above it, so the checker's hull-first answer is the mesh's (random configurations)."""
    scenario = make_scenario("clutter-hard", 9)
    hulls = HullArm(scenario.obstacles, urdf_file_path())
    sim = ArmSimulation(scenario.obstacles, "kinematic")
    rng = np.random.default_rng(24)
    seen = 0
    try:
        for q in rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD, size=(60, 7)):
            mesh = _mesh_min_per_link(sim, q, 0.15)
            hulls.place(q)
            np.testing.assert_allclose(hulls.ee_position_world(), sim.ee_position_world(), atol=1e-6)
            hull = hulls.link_distances(0.15)
            near = mesh < 0.15
            seen += int(np.count_nonzero(near))
            assert np.all(hull[near] >= mesh[near] - 1e-4)
            assert np.all(hull[near] <= mesh[near] + HULL_EXCESS_M)
            assert np.all(hull[~near] >= 0.15 - HULL_EXCESS_M)
    finally:
        sim.close()
    assert seen > 30


def test_margin_levels_agree_with_hull_distances_and_the_ee_point_distance() -> None:
    """One collision call per level answers what the hull distances and the EE point's exact
    surface distance answer, also within a few mm of the margins (random configurations and
    configurations pushed towards the obstacles)."""
    scenario = make_scenario("clutter-hard", 9)
    urdf = urdf_file_path()
    hulls, margins = HullArm(scenario.obstacles, urdf), HullMargins(scenario.obstacles, urdf)
    need = np.full(margins.num_links, 0.055)
    need[-1] = 0.049
    point_m = scenario.d_min - 0.003
    level = margins.level(need, point_m)
    rng = np.random.default_rng(7)
    near = 0
    for q in rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD, size=(400, 7)):
        hulls.place(q)
        d = hulls.link_distances(0.2)
        x = hulls.ee_position_world()
        point = min(o.surface_distance_m(x) for o in scenario.obstacles)
        expected = bool(np.all(d >= need) and point >= point_m)
        near += int(np.any(np.abs(d - need) < 0.005))
        assert margins.clear(level, q) == expected
    assert near > 10


def test_batched_checks_answer_and_count_as_one_check_at_a_time() -> None:
    """`first_invalid` on a motion's states gives the index and the counters that `valid` called
    on each state in turn gives (segments through free space, the margins' band, collisions and
    past a joint limit; strict and relaxed states mixed; after the relaxed level has moved)."""
    scenario = make_scenario("clutter-hard", 9)
    batched, single = (ArmClearanceChecker(scenario.obstacles, scenario.d_min, D_M, 0.044) for _ in range(2))
    rng = np.random.default_rng(11)
    middle = 0.5 * (iiwa.JOINT_LOWER_RAD + iiwa.JOINT_UPPER_RAD)
    outcomes = set()
    try:
        for trial in range(60):
            if trial == 30:                  # the relaxed level moves (in place in the batch pools)
                q_relax = next(q for q in middle + rng.normal(0.0, 0.8, (200, 7)) if single.margin_m(q, 0.004) < -0.01)
                batched.relax_for(q_relax)
                single.relax_for(q_relax)
                assert batched.relaxed_shift_m < -0.01
            a = middle + rng.normal(0.0, 0.8, 7)
            b = a + rng.normal(0.0, 0.6, 7)
            states = a + (b - a) * np.linspace(0.0, 1.0, int(rng.integers(2, 40)))[:, None]
            relaxed = rng.random(len(states)) < 0.3
            index = batched.first_invalid(states, relaxed)
            expected = next((i for i, (q, r) in enumerate(zip(states, relaxed)) if not single.valid(q, bool(r))),
                            len(states))
            assert index == expected
            assert batched.counters == single.counters
            outcomes.add(min(index, 1) if index < len(states) else 2)
    finally:
        batched.close()
        single.close()
    assert outcomes == {0, 1, 2}                     # failing at once, later, and never all seen


def test_remembered_ee_points_give_the_same_ee_lengths_bit_for_bit() -> None:
    """`ee_length_m` through EePoints (remembered configurations and sampled segments) equals it
    through the plain forward kinematics exactly, asked twice (the second time from the memo)."""
    hulls = HullArm([], urdf_file_path())
    points, fresh = EePoints(hulls), HullArm([], urdf_file_path())

    def plain(q: np.ndarray) -> np.ndarray:
        fresh.place(q)
        return fresh.ee_position_world()

    rng = np.random.default_rng(5)
    for _ in range(20):
        vertices = rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD, size=(int(rng.integers(2, 6)), 7))
        expected = ee_length_m(vertices, plain)
        assert ee_length_m(vertices, points) == expected
        assert ee_length_m(vertices, points) == expected


def test_ee_line_follows_the_straight_line_and_stops_at_an_invalid_state() -> None:
    """Free space: the path's EE is on the straight line (within the step's chord error) and at the
    goal; a validity that refuses states past the line's middle ends the candidate."""
    hulls = HullArm([], urdf_file_path())
    q0 = np.array([0.3, 0.5, -0.2, -1.2, 0.3, 0.8, 0.1])
    x0, _ = hulls.ee_point_and_jacobian(q0)
    goal = x0 + np.array([0.0, -0.35, 0.1])
    lower, upper = iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD
    path = follow_polyline(q0, np.array([x0, goal]), q0, lambda q: True, hulls.ee_point_and_jacobian, 0.05,
                           lower, upper)
    assert path is not None
    x = np.array([hulls.ee_point_and_jacobian(q)[0] for q in path])
    axis = (goal - x0) / np.linalg.norm(goal - x0)
    off_line = np.linalg.norm((x - x0) - ((x - x0) @ axis)[:, None] * axis, axis=1)
    assert np.max(off_line) < 0.005 and np.linalg.norm(x[-1] - goal) <= 0.002
    assert np.all(np.max(np.abs(np.diff(path, axis=0)), axis=1) < 0.2)

    def before_middle(q: np.ndarray) -> bool:
        return float((hulls.ee_point_and_jacobian(q)[0] - x0) @ axis) < 0.5 * float(np.linalg.norm(goal - x0))
    assert follow_polyline(q0, np.array([x0, goal]), q0, before_middle, hulls.ee_point_and_jacobian, 0.05,
                           lower, upper) is None
    ball = SphereObstacle(0.5 * (x0 + goal), radius_m=0.05)
    lines = candidate_polylines(x0, goal, [ball], 0.1)
    assert lines and all(len(line) == 3 for line in lines)          # the straight line is blocked
    assert all(ball.segment_clearance_m(a, b) >= 0.1 for line in lines for a, b in zip(line[:-1], line[1:]))


def test_ee_line_candidates_match_the_exact_clearances_of_every_segment() -> None:
    """The bounding-sphere shortcut of `candidate_polylines` keeps exactly the polylines whose
    every segment keeps d_min + EE_LINE_MARGIN_M from every obstacle by the obstacles' own
    clearances (random balls and rotated boxes near the line)."""
    from armbug.supervisors.ee_line import EE_LINE_MARGIN_M, VIA_DIRECTIONS, VIA_OFFSETS_M

    rng = np.random.default_rng(24)
    start, goal, d_min = np.array([0.5, -0.3, 0.4]), np.array([0.4, 0.35, 0.5]), 0.1
    kept_total = 0
    for _ in range(12):
        obstacles: list[SphereObstacle | BoxObstacle] = []
        for _ in range(4):
            centre = start + rng.uniform(0.0, 1.0) * (goal - start) + rng.normal(0.0, 0.2, 3)
            if rng.uniform() < 0.5:
                obstacles.append(SphereObstacle(center_world=centre, radius_m=float(rng.uniform(0.02, 0.1))))
            else:
                quat = rng.normal(size=4)
                obstacles.append(BoxObstacle(center_world=centre, half_extents_m=rng.uniform(0.02, 0.1, 3),
                                             quat_xyzw=quat / np.linalg.norm(quat)))
        kept = candidate_polylines(start, goal, obstacles, d_min)
        need = d_min + EE_LINE_MARGIN_M
        line = np.linalg.norm(goal - start)
        exact = [c for c in candidate_polylines(start, goal, [], d_min)
                 if all(o.segment_clearance_m(a, b) >= need for a, b in zip(c[:-1], c[1:]) for o in obstacles)]
        assert len(exact) <= 1 + len(VIA_OFFSETS_M) * VIA_DIRECTIONS and line > 0.0
        assert [c.tolist() for c in kept] == [c.tolist() for c in exact]
        kept_total += len(kept)
    assert kept_total > 0


def test_random_shortcut_never_lengthens_the_ee_path_and_repeats_with_the_seed() -> None:
    """A detour through a far joint configuration: the shortcut's EE path is shorter, its every
    new segment valid, and the same generator seed gives the same path."""
    hulls = HullArm([], urdf_file_path())

    def ee(q: np.ndarray) -> np.ndarray:
        hulls.place(q)
        return hulls.ee_position_world()
    a = np.array([0.3, 0.5, -0.2, -1.2, 0.3, 0.8, 0.1])
    vertices = np.array([a, a + np.array([1.2, 0.4, -0.5, 0.6, 0.2, -0.4, 0.0]),
                         a + np.array([0.3, -0.2, 0.1, 0.2, 0.0, 0.0, 0.0])])
    checked: list[np.ndarray] = []

    def valid(q: np.ndarray) -> bool:
        checked.append(q)
        return True
    runs = [random_ee_shortcut(vertices, valid, ee, 0.05, np.random.default_rng(3), 40, lambda: False)
            for _ in range(2)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert ee_length_m(runs[0], ee) < 0.9 * ee_length_m(vertices, ee)
    np.testing.assert_array_equal(runs[0][0], vertices[0])
    np.testing.assert_array_equal(runs[0][-1], vertices[-1])
    assert checked


def test_ee_smoothing_shortens_the_ee_path_and_keeps_every_checked_state_valid() -> None:
    """A straight joint motion that swings the EE: in free space the smoothed knots' EE path
    (sampled densely, independently of the smoothing's own sampling) is within 2 % of the EE's
    chord; with a forbidden ball on the EE's chord (the joint motion passes beside it) every knot
    and every state between knots at the resolution stays outside it,
    the ends stay, and the same input gives the same path."""
    hulls = HullArm([], urdf_file_path())

    def ee(q: np.ndarray) -> np.ndarray:
        hulls.place(q)
        return hulls.ee_position_world()
    a = np.array([0.3, 0.5, -0.2, -1.2, 0.3, 0.8, 0.1])
    b = a + np.array([1.4, -0.3, 0.6, 0.5, -0.4, 0.3, 0.2])
    vertices = np.array([a, b])
    lower, upper = iiwa.IIWA14.joint_lower_rad, iiwa.IIWA14.joint_upper_rad

    def dense_m(path: np.ndarray) -> float:
        x = np.array([ee(q) for q in round_corners(path, lambda q: True)])
        return float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))
    free = ee_smooth(vertices, lambda q: True, hulls.ee_point_and_jacobian, 0.05, lower, upper, lambda: False)
    chord_m = float(np.linalg.norm(ee(b) - ee(a)))
    assert dense_m(vertices) > 1.15 * chord_m                   # the joint motion swings the EE ...
    assert dense_m(free) < 1.02 * chord_m                       # ... the smoothed one goes nearly straight
    centre = 0.5 * (ee(a) + ee(b))
    radius_m = 0.8 * min(float(np.linalg.norm(ee(q) - centre)) for q in round_corners(vertices, lambda q: True))

    def outside(q: np.ndarray) -> bool:
        return float(np.linalg.norm(ee(q) - centre)) > radius_m
    runs = [ee_smooth(vertices, outside, hulls.ee_point_and_jacobian, 0.05, lower, upper, lambda: False)
            for _ in range(2)]
    np.testing.assert_array_equal(runs[0], runs[1])
    path = runs[0]
    np.testing.assert_array_equal(path[0], a)
    np.testing.assert_array_equal(path[-1], b)
    for p, q in zip(path[:-1], path[1:]):
        steps = max(1, int(np.ceil(np.max(np.abs(q - p)) / 0.05)))
        assert all(outside(p + (q - p) * k / steps) for k in range(steps + 1))
    assert dense_m(path) <= dense_m(vertices)


def _random_corner_path(rng: np.random.Generator) -> np.ndarray:
    vertices = np.array([iiwa.HOME_Q_RAD + rng.uniform(-0.7, 0.7, 7) for _ in range(4)])
    return round_corners(vertices, lambda q: True)


def test_time_law_keeps_joint_speed_acceleration_and_ee_speed_limits() -> None:
    """Sampled 50x denser than its gridpoints: |qd| and |qdd| within the limits, the EE speed
    (finite differences of the EE point, forward kinematics) within the cap; rest to rest."""
    hulls = HullArm([], urdf_file_path())

    def ee(q: np.ndarray) -> np.ndarray:
        hulls.place(q)
        return hulls.ee_position_world()

    speed = iiwa.JOINT_SPEED_LIMIT_RAD_S
    accel = speed / arm_aware.ACCEL_TIME_S
    cap = 0.3
    rng = np.random.default_rng(7)
    for _ in range(2):
        path = _random_corner_path(rng)
        plan = time_plan(path, speed, accel, ee, cap)
        t = np.linspace(0.0, plan.duration_s, 5000)
        qd = plan.trajectory(t, 1)
        qdd = plan.trajectory(t, 2)
        x = np.array([ee(q) for q in plan.trajectory(t)])
        v_ee = np.linalg.norm(np.diff(x, axis=0), axis=1) / np.diff(t)
        assert np.max(np.abs(qd) / speed) <= 1.0
        assert np.max(np.abs(qdd) / accel) <= 1.0
        assert np.max(v_ee) <= cap
        assert np.max(v_ee) >= 0.6 * LIMIT_FRACTION * cap          # and it is not needlessly slow
        np.testing.assert_allclose(plan.sample(0.0)[0], path[0], atol=1e-9)
        np.testing.assert_allclose(plan.sample(plan.duration_s)[0], path[-1], atol=1e-9)
        np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-6)


def _two_box_scene(moving: SphereObstacle | None = None) -> Scenario:
    obstacles: list = [BoxObstacle(center_world=np.array([-0.45, 0.0, 0.55]),
                                   half_extents_m=np.array([0.08, 0.04, 0.1]))]
    if moving is not None:
        obstacles.append(moving)
    return Scenario(name="two-box", seed=3, start=np.array([-0.4, -0.25, 0.75]),
                    target=np.array([-0.4, 0.25, 0.3]), d_min=0.1, obstacles=tuple(obstacles))


def test_a_plan_invalidated_mid_track_is_reported_with_the_time_it_fails() -> None:
    """PlanValidity with obstacles at a time: a sphere due where the plan will be at 60 % of
    its time invalidates it from then on; the same sphere elsewhere does not."""
    scenario = _two_box_scene()
    checker = ArmClearanceChecker(scenario.obstacles, scenario.d_min, D_M, 0.044)
    try:
        q_a = iiwa.HOME_Q_RAD + np.array([0.5, 0.3, 0.0, -0.6, 0.0, 0.4, 0.0])
        q_b = iiwa.HOME_Q_RAD + np.array([-0.5, 0.5, 0.0, -0.9, 0.0, 0.2, 0.0])
        path = round_corners(np.array([q_a, q_b]), lambda q: True)
        plan = time_plan(path, iiwa.JOINT_SPEED_LIMIT_RAD_S, iiwa.JOINT_SPEED_LIMIT_RAD_S / 0.25,
                         lambda q: _ee(checker, q), 0.3)
        tracker = PlanTracker(plan, 1 / 240, 0.0)
        validity = PlanValidity(checker)
        assert validity.first_invalid(tracker, 0.0, lambda t: scenario.obstacles) is None
        due = 0.6 * plan.duration_s
        q_due = plan.sample(due)[0]
        x_due = _ee(checker, q_due)
        ball = SphereObstacle(center_world=x_due + np.array([0.0, 0.0, 0.02]), radius_m=0.03)

        def arriving(t: float) -> list:
            return [*scenario.obstacles, ball] if t >= due - 0.05 else list(scenario.obstacles)

        found = validity.first_invalid(tracker, 0.0, arriving)
        assert found is not None and due - 0.15 <= found <= due + 0.15
        far = replace(ball, center_world=np.array([0.6, 0.6, 1.5]))
        assert validity.first_invalid(tracker, 0.0, lambda t: [*scenario.obstacles, far]) is None
        # a sphere on its way there (constant velocity): where it is now misses the plan, where
        # its own motion puts it (`predicted`, the workcell's seam) does not
        velocity = np.array([0.0, 0.0, -0.5])
        coming = SphereObstacle(center_world=ball.center_world - velocity * due, radius_m=0.03,
                                velocity_world=velocity)
        now = [*scenario.obstacles, coming]
        assert validity.first_invalid(tracker, 0.0, lambda t: now) is None
        found = validity.first_invalid(tracker, 0.0, predicted(now))
        assert found is not None and due - 0.3 <= found <= due + 0.15
    finally:
        checker.close()


def _ee(checker: ArmClearanceChecker, q: np.ndarray) -> np.ndarray:
    checker.hulls.place(q)
    return checker.hulls.ee_position_world()


def test_planning_capped_when_the_wall_time_cap_ends_an_attempt(monkeypatch: pytest.MonkeyPatch) -> None:
    """A zero wall-time cap ends the attempt before its check budget: the plan says `capped`,
    and so does the trial's result (`planning_capped`), which ends as no_path."""
    scenario = _two_box_scene()
    checker = ArmClearanceChecker(scenario.obstacles, scenario.d_min, D_M, 0.044)
    try:
        q_a = iiwa.HOME_Q_RAD + np.array([0.5, 0.3, 0.0, -0.6, 0.0, 0.4, 0.0])
        q_b = iiwa.HOME_Q_RAD + np.array([-0.5, 0.5, 0.0, -0.9, 0.0, 0.2, 0.0])
        assert plan_joint_path(checker, q_a, q_b, 0.0, seed=1).capped
        assert not plan_joint_path(checker, q_a, q_b, 5.0, seed=1, check_budget=50).capped
    finally:
        checker.close()
    monkeypatch.setattr(arm_aware, "PLANNING_TIME_CAP_S", 0.0)
    defaults = arm_aware.ArmAwareSupervisor.__init__.__defaults__ or ()
    monkeypatch.setattr(arm_aware.ArmAwareSupervisor.__init__, "__defaults__", (0.0, *defaults[1:]))
    result = run_trial(scenario, planner="rrt-connect", controller="qp", sim="kinematic", max_time=1.0,
                       controller_params={"arm_clearance": D_M})
    assert result.metrics["planning_capped"] is True
    assert result.status == "no_path"
    free = run_trial(scenario, planner="go-to-goal", controller="qp", sim="kinematic", max_time=0.2)
    assert free.metrics["planning_capped"] is False


def _replay_min_link_clearance(scenario: Scenario, q: np.ndarray) -> float:
    """The smallest link-obstacle mesh distance [m] of the recorded joint path in a fresh
    PyBullet client, the obstacles advanced one control step per row (as the trial moved them)."""
    sim = ArmSimulation([o.clone() for o in scenario.obstacles], "kinematic")
    try:
        best = np.inf
        for row in q:
            sim.reset(row)
            links, _, distance, _, _ = sim.arm_proximity_arrays(0.0)
            keep = links >= 0
            best = min(best, float(np.min(distance[keep])))
            sim.step(np.zeros(7))
        return best
    finally:
        sim.close()


@pytest.mark.slow
def test_a_sphere_moving_into_a_tracked_plan_keeps_every_link_clear() -> None:
    """rrt-connect plans at t = 0 round a box; a sphere then moves into where the EE will be half
    way through the plan. Tracked through the QP (and handed back once the re-check sees it), every
    link keeps D - 1 cm -- in an independent replay in a fresh client too. (Before issue 24 the
    plan's joint velocities went round the QP: the sphere hit the arm.)"""
    static = run_trial(_two_box_scene(), planner="rrt-connect", controller="qp", sim="kinematic",
                       controller_params={"arm_clearance": D_M}, max_time=6.0)
    assert static.status == "reached" and static.metrics["fallback_count"] == 1
    traj = static.trajectory
    mid = int(np.searchsorted(traj.t, 0.5 * static.metrics["fallback_time"]))
    t_mid, x_mid = float(traj.t[mid]), traj.x[mid]
    speed = 0.25
    direction = np.array([1.0, 0.0, 0.0])
    ball = SphereObstacle(center_world=x_mid + direction * speed * t_mid, radius_m=0.04,
                          velocity_world=-direction * speed)
    scenario = _two_box_scene(ball)
    result = run_trial(scenario, planner="rrt-connect", controller="qp", sim="kinematic",
                       controller_params={"arm_clearance": D_M}, max_time=6.0)
    assert result.status != "collision"
    assert result.metrics["min_clearance_arm"] >= BAR_M
    assert _replay_min_link_clearance(scenario, result.trajectory.q) >= BAR_M - 1e-3


BUSY = "import time\nt = time.time()\nwhile time.time() - t < 60: pass\n"


@pytest.mark.slow
def test_same_seed_bit_identical_with_a_cpu_heavy_process_beside() -> None:
    """Planning ends on check budgets and OMPL is seeded from the trial: a repeat while another
    process keeps a core busy gives the same trajectory, bit for bit."""
    scenario = _two_box_scene()

    def run() -> np.ndarray:
        r = run_trial(scenario, planner="rrt-connect", controller="qp", sim="kinematic", max_time=3.0,
                      controller_params={"arm_clearance": D_M}, seed=5)
        return np.concatenate([r.trajectory.q.ravel(), r.trajectory.x.ravel(), r.trajectory.t])

    first = run()
    busy = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(2)]
    try:
        second = run()
    finally:
        for process in busy:
            process.kill()
            process.wait()
    assert first.shape == second.shape and np.array_equal(first, second)
