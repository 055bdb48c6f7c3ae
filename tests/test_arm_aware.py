"""Issue 13: arm-aware avoidance -- clear IK, the stall window, the OMPL fallback, no_path, the planner."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armbug.control.qp import ee_link_clearance_rule
from armbug.core.config import PLANNER_NAMES, STATUSES
from armbug.core.obstacles import SphereObstacle
from armbug.core.scenario import Scenario, clutter_scenario, seed_scenario
from armbug.planners.arm_aware import ArmAwarePlanner
from armbug.robots import ArmSimulation
from armbug.robots.ik import solve_clear_ik
from armbug.supervisors import arm_aware
from armbug.supervisors.clearance import ArmClearanceChecker
from armbug.supervisors.ompl_fallback import RELAXED_RADIUS_RAD, JointPlan, plan_joint_path
from armbug.supervisors.tracking import StallDetector
from armbug.trial import run_trial

ARM_CLEARANCE_M = 0.05
DT_S = 1.0 / 240.0


def test_names_and_status_are_declared() -> None:
    assert {"arm-aware", "rrt-connect"} <= set(PLANNER_NAMES)
    assert "no_path" in STATUSES


def test_stall_window_sees_creeping_with_speed_blips() -> None:
    """0.2 mm/s with a 2 mm/s blip every 0.5 s: the per-step rule never fires, the window does."""
    detector = StallDetector(DT_S)
    x, stalled_at = np.zeros(3), None
    for k in range(int(3.0 / DT_S)):
        speed = 0.002 if k % 120 == 0 else 0.0002
        x = x + np.array([speed * DT_S, 0.0, 0.0])
        if detector.update(x, 1.0 - x[0]) and stalled_at is None:
            stalled_at = k * DT_S
    assert stalled_at is not None and stalled_at < 1.1
    moving = StallDetector(DT_S)
    assert not any(moving.update(np.array([0.05 * k * DT_S, 0.0, 0.0]), 1.0 - 0.05 * k * DT_S)
                   for k in range(int(3.0 / DT_S)))


def _elbow_scenario() -> Scenario:
    """A ball where the home-seeded IK puts the elbow, far (0.45 m) from the end effector's line."""
    start, target = np.array([-0.45, -0.3, 0.45]), np.array([-0.45, 0.3, 0.45])
    ball = SphereObstacle(np.array([-0.13, 0.0, 0.76]), radius_m=0.05)
    return Scenario(name="elbow", seed=0, start=start, target=target, d_min=0.1, obstacles=(ball,))


def test_clear_start_ik_where_the_plain_ik_puts_a_link_inside() -> None:
    """Failure (a): boundary following starts with a link in the ball; arm-aware finds a clear start."""
    params = {"arm_clearance": ARM_CLEARANCE_M}
    plain = run_trial(_elbow_scenario(), planner="boundary-following", controller="qp", sim="kinematic",
                      controller_params=params, max_time=5.0)
    assert plain.status == "collision" and plain.metrics["time"] == 0.0
    aware = run_trial(_elbow_scenario(), planner="arm-aware", controller="qp", sim="kinematic",
                      controller_params=params, max_time=5.0)
    assert aware.status == "reached"
    assert aware.metrics["min_clearance_arm"] >= ARM_CLEARANCE_M - 0.01


@pytest.mark.slow
def test_local_minimum_that_boundary_following_fails_and_arm_aware_reaches() -> None:
    """clutter seed 27 at 5 cm: the arm wedges (a link at its clearance blocks the EE's chosen way),
    for boundary following and for the plain servo alike, on the same (mesh) link geometry
    arm-aware's QP uses."""
    scenario = clutter_scenario(27)
    params = {"arm_clearance": ARM_CLEARANCE_M, "link_model": "mesh"}
    for planner in ("boundary-following", "go-to-goal"):
        plain = run_trial(scenario, planner=planner, controller="qp", controller_params=params)
        assert plain.status in ("deadlock", "timeout")
        # Stuck with a link at its clearance while the end effector is off its own boundary.
        assert plain.trajectory.d_arm[-1] <= ARM_CLEARANCE_M + 0.002
        assert plain.trajectory.d_ee[-1] > scenario.d_min
    aware = run_trial(scenario, planner="arm-aware", controller="qp",
                      controller_params={"arm_clearance": ARM_CLEARANCE_M})
    assert aware.status == "reached" and aware.metrics["link_model"] == "mesh"
    assert aware.metrics["min_clearance_arm"] >= ARM_CLEARANCE_M - 0.01
    assert aware.metrics["fallback_count"] + aware.metrics["rechoices"] >= 1


def _plan_on(scenario: Scenario, seed: int) -> tuple[JointPlan, np.ndarray, np.ndarray, float]:
    ee = ee_link_clearance_rule(ARM_CLEARANCE_M, scenario.d_min, "mesh")
    sim = ArmSimulation(list(scenario.obstacles), "kinematic")
    rng = np.random.default_rng(seed)
    try:
        q_s = solve_clear_ik(sim, scenario.start, ARM_CLEARANCE_M, ee, rng, "start")
        q_t = solve_clear_ik(sim, scenario.target, ARM_CLEARANCE_M, ee, rng, "target")
    finally:
        sim.close()
    checker = ArmClearanceChecker(scenario.obstacles, scenario.d_min, ARM_CLEARANCE_M, ee)
    try:
        return plan_joint_path(checker, q_s, q_t, 5.0), q_s, q_t, ee
    finally:
        checker.close()


def test_ompl_path_keeps_the_clearance_in_an_independent_check() -> None:
    """Every waypoint, and 4 points between each, checked with a fresh simulation's mesh distances."""
    scenario = clutter_scenario(2)
    plan, q_s, q_t, ee = _plan_on(scenario, 0)
    assert plan.path_rad is not None
    path = plan.path_rad
    assert np.allclose(path[0], q_s) and np.allclose(path[-1], q_t)
    sim = ArmSimulation(list(scenario.obstacles), "kinematic")
    try:
        for a, b in zip(path[:-1], path[1:]):
            for s in np.linspace(0.0, 1.0, 5):
                q = a + s * (b - a)
                sim.reset(q)
                links, _, distance, _, _ = sim.arm_proximity_arrays(0.2)
                need = np.where(links == 6, ee, ARM_CLEARANCE_M)
                interior = min(np.max(np.abs(q - q_s)), np.max(np.abs(q - q_t))) >= RELAXED_RADIUS_RAD
                slack = 0.001 if interior else 0.01
                assert np.all(distance[links >= 0] >= need[links >= 0] - slack)
                x = sim.ee_position_world()
                assert min(o.surface_distance_m(x) for o in scenario.obstacles) >= scenario.d_min - 0.01
    finally:
        sim.close()


class _DisconnectedChecker:
    """Valid only within 0.3 rad of two configurations 2 rad apart: no path exists."""

    def __init__(self, q_a: np.ndarray, q_b: np.ndarray) -> None:
        self.q_a, self.q_b = q_a, q_b

    def relax_for(self, q_rad: np.ndarray) -> None:
        pass

    def valid(self, q_rad: np.ndarray, relaxed: bool = False) -> bool:
        return min(float(np.max(np.abs(q_rad - self.q_a))), float(np.max(np.abs(q_rad - self.q_b)))) < 0.3


def test_impossible_problem_ends_without_a_plan_within_the_cap() -> None:
    q_a, q_b = np.zeros(7), np.full(7, 2.0 / 7.0 ** 0.5)
    cap_s = 0.5
    started = time.perf_counter()
    plan = plan_joint_path(_DisconnectedChecker(q_a, q_b), q_a, q_b, cap_s)   # type: ignore[arg-type]
    assert plan.path_rad is None
    assert time.perf_counter() - started < cap_s + 0.5


def test_no_plan_ends_the_trial_as_no_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """rrt-connect on a scenario whose joint space is cut in two (the checker above): status no_path."""
    def disconnected(checker: object, q_from: np.ndarray, q_to: np.ndarray, cap_s: float,
                     **_: object) -> JointPlan:
        return plan_joint_path(_DisconnectedChecker(q_from, q_to), q_from, q_to, 0.3)   # type: ignore[arg-type]

    monkeypatch.setattr(arm_aware, "plan_joint_path", disconnected)
    result = run_trial(clutter_scenario(0), planner="rrt-connect", controller="qp", sim="kinematic",
                       controller_params={"arm_clearance": ARM_CLEARANCE_M}, max_time=5.0)
    assert result.status == "no_path"
    assert result.metrics["time"] < 0.1
    assert result.metrics["planning_time"] > 0.0
    assert result.metrics["planning_capped"] is True      # the stub's attempts end on their 0.3 s cap


def test_rrt_connect_plans_and_tracks_to_the_target() -> None:
    result = run_trial(clutter_scenario(1), planner="rrt-connect", controller="qp", sim="kinematic",
                       controller_params={"arm_clearance": ARM_CLEARANCE_M})
    assert result.status == "reached"
    assert result.metrics["fallback_count"] == 1
    assert result.metrics["min_clearance_arm"] >= ARM_CLEARANCE_M - 0.01


@pytest.mark.slow
def test_seed_experiment_runs_no_fallback() -> None:
    """On seed scenarios arm-aware is boundary following: no fallback, the same path ratio."""
    for seed in range(5):
        result = run_trial(seed_scenario(seed), planner="arm-aware")
        assert result.status == "reached"
        assert result.metrics["fallback_count"] == 0
        assert result.metrics["path_ratio"] <= 1.02


def test_no_clear_start_is_bad_input(tmp_path: Path) -> None:
    """A plate between the base and a start above it: no configuration keeps every link clear: exit 2, one line."""
    scenario = {"name": "no-clear", "seed": 0, "start": [-0.4, -0.25, 0.9], "target": [-0.5, 0.0, 0.3],
                "d_min": 0.1, "obstacles": [{"type": "box", "center": [-0.5, 0.0, 0.75],
                                             "half_extents": [0.6, 0.6, 0.01]}]}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "armbug.cli", "run", "--scenario", str(path), "--planner",
                           "arm-aware", "--controller", "qp", "--arm-clearance", "0.05", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "start" in proc.stderr
    assert not out.exists()


def test_steer_turns_the_following_plane_through_where_the_arm_is() -> None:
    """After `steer`, the EE moves along the chosen direction, not back towards the plane
    through the old entry point (review finding: the stale plane point pulled 0.29 m/s across)."""
    from armbug.core.obstacles import PointObstacle
    from armbug.planners import make_planner

    obstacle = PointObstacle(np.array([0.0, 0.0, 0.0]))
    planner = make_planner("arm-aware", np.array([0.0, 0.5, 0.0]), 0.2)
    x_entry = np.array([0.0, -0.2, 0.0])                       # on the d_min sphere, head on
    planner.plan(x_entry, [obstacle])
    x_now = np.array([0.0, -0.2 * np.cos(0.3), 0.2 * np.sin(0.3)])  # moved along the boundary
    _, n = obstacle.distance_and_normal(x_now)
    direction = np.array([1.0, 0.0, 0.0])                       # already tangent at x_now
    assert isinstance(planner, ArmAwarePlanner)
    assert planner.steer(direction, n, x_now)
    v = planner.plan(x_now, [obstacle]).v_des_world
    np.testing.assert_allclose(v / np.linalg.norm(v), direction, atol=1e-6)


@pytest.mark.parametrize("options", [{"sim": "point"}, {"scenario": "seed-2d"}])
def test_supervised_planners_need_the_arm(options: dict[str, Any]) -> None:
    from armbug.core.errors import InputError
    from armbug.core.scenario import make_scenario

    scenario = make_scenario(options.pop("scenario", "seed"), 0)
    for planner in ("arm-aware", "rrt-connect"):
        with pytest.raises(InputError, match="planner"):
            run_trial(scenario, planner=planner, **options)


def test_bad_planner_parameters_leave_no_pybullet_client() -> None:
    import pybullet

    from armbug.core.errors import InputError
    from armbug.core.scenario import make_scenario

    before = [c for c in range(16) if pybullet.getConnectionInfo(c)["isConnected"]]
    for suite in ("seed", "seed-2d"):
        with pytest.raises(InputError, match="bogus"):
            run_trial(make_scenario(suite, 0), planner_params={"bogus": 1.0})
    assert [c for c in range(16) if pybullet.getConnectionInfo(c)["isConnected"]] == before


def test_same_seed_same_plan_and_trajectory() -> None:
    """OMPL seeded from the trial's generator and stopped by a check budget: a repeat is bit-identical,
    another trial seed plans differently."""
    def run(seed: int) -> np.ndarray:
        result = run_trial(clutter_scenario(1), planner="rrt-connect", controller="qp", sim="kinematic",
                           controller_params={"arm_clearance": ARM_CLEARANCE_M}, seed=seed)
        assert result.status == "reached"
        return result.trajectory.q

    first, again, other = run(7), run(7), run(8)
    assert first.shape == again.shape and np.array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)


def test_checker_plans_against_where_obstacles_are_now() -> None:
    """A ball 0.5 m beside the upright arm's EE, then moved onto it: after `sync` the same q is invalid."""
    q = np.zeros(7)
    probe = ArmSimulation([], "kinematic")
    try:
        probe.reset(q)
        ee = probe.ee_position_world()
    finally:
        probe.close()
    ball = SphereObstacle(ee + np.array([0.5, 0.0, 0.0]), radius_m=0.05)
    checker = ArmClearanceChecker([ball], 0.1, ARM_CLEARANCE_M, 0.04)
    try:
        assert checker.valid(q)
        checker.sync([ball])                                      # nothing moved: still valid
        assert checker.valid(q)
        moved = ball.clone()
        moved.center_world = ee.copy()
        checker.sync([moved])
        assert not checker.valid(q)
        assert np.allclose(checker.obstacles[0].center_world, ee)
    finally:
        checker.close()


def test_a_plan_from_a_backoff_configuration_retraces_the_recorded_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """The planner is offered the configurations 1, 2, ... s back; a plan leaving from the one
    2 s back is tracked from where the arm is: the recorded joint path back to it, then the plan,
    shortened as one (here, nothing in the way, to the straight segment)."""
    from armbug.planners import make_planner

    dt_s = 0.1
    offered: dict[str, list[np.ndarray]] = {}
    plan_path = np.array([[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.4, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0]])  # from 2 s back

    def fake_plan(checker: object, q_from: np.ndarray, q_to: np.ndarray, cap_s: float,
                  **options: object) -> JointPlan:
        if not options["backoff_rad"]:                # stage 0, from the wedge alone: nothing found
            return JointPlan(None, 0.01)
        offered["backoff"] = list(options["backoff_rad"])  # type: ignore[call-overload]
        return JointPlan(plan_path.copy(), 0.01, start_index=2)

    monkeypatch.setattr(arm_aware, "plan_joint_path", fake_plan)
    monkeypatch.setattr(arm_aware.ArmAwareSupervisor, "_task_plan", lambda self, q: None)   # no EE-line stage
    monkeypatch.setattr(arm_aware.ArmAwareSupervisor, "_direct_plan", lambda self, q: None)  # nor direct one
    monkeypatch.setattr(arm_aware, "ee_smooth", lambda vertices, *args: vertices)   # nor the EE smoothing
    planner = make_planner("arm-aware", np.array([0.5, 0.0, 0.5]), 0.1)
    planner.reset(np.random.default_rng(0))
    checker = ArmClearanceChecker([], 0.1, ARM_CLEARANCE_M, 0.04)
    try:
        supervisor = arm_aware.ArmAwareSupervisor(planner, checker, np.zeros(7), dt_s, plan_at_start=False)
        steps = 31                                                 # 3 s of history, q_0 = 0.01 k on joint 0
        for k in range(steps):
            supervisor._history.append(np.array([0.01 * k, 0, 0, 0, 0, 0, 0], dtype=float))
        q_now = supervisor._history[-1]
        supervisor._fallback(q_now)
    finally:
        checker.close()
    backoff = offered["backoff"]
    assert [round(float(q[0]), 6) for q in backoff] == [0.2, 0.1, 0.0]       # 1, 2, 3 s back
    assert supervisor.tracker is not None
    path = supervisor.tracker.path_rad         # from where the arm is, the retrace and the plan shortened
    np.testing.assert_allclose(path[0], q_now)
    np.testing.assert_allclose(path[-1], plan_path[-1])
    # nothing in the way: shortening cuts across the turn -- the straight joint segment to the plan's end
    along = (path - q_now) @ (plan_path[-1] - q_now) / np.sum((plan_path[-1] - q_now) ** 2)
    np.testing.assert_allclose(path, q_now + along[:, None] * (plan_path[-1] - q_now), atol=1e-12)
    assert np.all(np.diff(along) >= 0.0)


def test_the_direct_stage_takes_the_cheapest_valid_straight_joint_motion(monkeypatch: pytest.MonkeyPatch) -> None:
    """From a stall, straight joint segments to the target configuration are tried from the
    stall, the backoff configurations and the oldest recorded one, cheapest EE first: here the
    segments from the last 2 s cross a (fake) forbidden region, the one from 2 s back does not,
    and it wins over the one from 3 s back (a shorter retrace of the EE's swing round the base);
    the plan starts where the arm is."""
    from armbug.planners import make_planner

    dt_s = 0.1
    bent = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0])         # joint 0 swings the EE round the base
    q_target = bent + np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0])

    calls = [0]

    def forbidden(checker: object, ends: object) -> Any:
        def valid(q: np.ndarray) -> bool:
            calls[0] += 1
            return not (q[0] > 0.105 and q[1] > bent[1] + 0.05)        # the retrace itself passes
        return valid

    monkeypatch.setattr(arm_aware, "relaxed_validity", forbidden)
    planner = make_planner("arm-aware", np.array([0.5, 0.0, 0.5]), 0.1)
    planner.reset(np.random.default_rng(0))
    checker = ArmClearanceChecker([], 0.1, 0.05, 0.04)
    try:
        supervisor = arm_aware.ArmAwareSupervisor(planner, checker, q_target, dt_s, plan_at_start=False)
        for k in range(31):                                        # 3 s of history, q_0 = 0.01 k
            supervisor._history.append(bent + np.array([0.01 * k, 0, 0, 0, 0, 0, 0]))
        q_now = supervisor._history[-1]
        plan = supervisor._direct_plan(q_now)
    finally:
        checker.close()
    assert plan is not None and plan.vertices_rad is not None
    vertices = plan.vertices_rad
    np.testing.assert_allclose(vertices[0], q_now)
    np.testing.assert_allclose(vertices[-1], q_target)
    np.testing.assert_allclose(vertices[-2], bent + [0.1, 0, 0, 0, 0, 0, 0], atol=1e-12)   # from 2 s back
    assert np.all(vertices[:-1, 1:] == bent[1:])                 # the knots are the recorded path
    assert 0 < calls[0] <= arm_aware.DIRECT_STAGE_CHECKS
    assert plan.path_rad is not None and float(np.max(np.abs(np.diff(plan.path_rad, axis=0)))) <= 0.0100001


@pytest.mark.slow
def test_the_reactive_planner_takes_over_from_a_plan_once_past_the_wedge(monkeypatch: pytest.MonkeyPatch) -> None:
    """clutter 27 wedges the arm and falls back to a joint-space plan; the supervisor hands
    back before the plan's end, and from there the EE goes to the goal about straight (the
    reactive planner drives it: the joint-space plan's EE path wanders)."""
    handed: list[np.ndarray] = []
    may_hand_back = arm_aware.ArmAwareSupervisor._may_hand_back

    def spy(self: arm_aware.ArmAwareSupervisor, x_world: np.ndarray, q_rad: np.ndarray) -> bool:
        ok = may_hand_back(self, x_world, q_rad)
        if ok:
            handed.append(np.array(x_world))
        return ok

    monkeypatch.setattr(arm_aware.ArmAwareSupervisor, "_may_hand_back", spy)
    scenario = clutter_scenario(27)
    result = run_trial(scenario, planner="arm-aware", controller="qp", sim="dynamic",
                       controller_params={"arm_clearance": ARM_CLEARANCE_M})
    assert result.status == "reached"
    assert result.metrics["fallback_count"] == 1
    assert result.metrics["handbacks"] == 1 and len(handed) == 1
    x = result.trajectory.x
    k = int(np.argmin(np.linalg.norm(x - handed[0], axis=1)))
    assert float(np.linalg.norm(x[k] - handed[0])) < 1e-9
    after_m = float(np.sum(np.linalg.norm(np.diff(x[k:], axis=0), axis=1)))
    straight_m = float(np.linalg.norm(np.asarray(scenario.target) - x[k]))
    assert straight_m > 0.05                                        # handed back well before the end
    assert after_m < 1.2 * straight_m
    assert result.metrics["fallback_time"] < result.metrics["time"] - 1.0
