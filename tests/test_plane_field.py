"""Issue 25: the planar boundary follower terminates -- it reaches round separate convex obstacles,
ends `loop` within one circuit on a trap, for every 2-D robot and sim -- chooses its side by the
hull estimate, keeps the Husky's controlled point within 2 cm of d_min in corners, and takes its
time limit from the map. Checked against independent geometry: the obstacles' own distances at
the recorded points and poses, the visibility graph's shortest path (core.yardstick)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from armbug.core.config import PLANE_TIME_MULTIPLE, TrialConfig, time_limit_s
from armbug.core.husky import HALF_LENGTH_M, HALF_WIDTH_M
from armbug.core.obstacles import BoxObstacle, Obstacle, SphereObstacle
from armbug.core.planar import footprint_box, footprint_clearance_m
from armbug.core.planar_map import joined_components, obstacle_gap_m, side_lengths_m
from armbug.core.scenario import Scenario, make_scenario
from armbug.core.scenario_2d import concave_shape
from armbug.core.yardstick import visibility_shortest_path_m
from armbug.planners import make_planner
from armbug.planners.planar_barrier import barrier_filter
from armbug.trial import TrialResult, run_trial

DIP_TOLERANCE_M = 0.02
"""The controlled point may dip this far [m] inside d_min (issue 25)."""
CORNER_BAND_M = 0.05
"""Within d_min + this [m] of two obstacles at once: in a concave corner."""


def _shadow_map() -> Scenario:
    """The issue's five-obstacle map: a disc first, then a box whose d_min region lies across the
    straight line from every point of the disc's d_min circle to the goal, and three off the line."""
    obstacles: tuple[Obstacle, ...] = (
        SphereObstacle(np.array([-1.5, 0.3]), radius_m=0.5),
        BoxObstacle(np.array([1.3, 0.0]), half_extents_m=np.array([0.3, 1.4]), yaw_rad=0.2),
        SphereObstacle(np.array([-1.0, 3.5]), radius_m=0.4),
        BoxObstacle(np.array([3.0, -3.2]), half_extents_m=np.array([0.3, 0.3]), yaw_rad=0.5),
        SphereObstacle(np.array([1.0, -4.0]), radius_m=0.3))
    return Scenario(name="shadow", seed=0, start=np.array([-4.0, 0.0]), target=np.array([4.0, 0.2]),
                    d_min=0.7, obstacles=obstacles)


def _replay_clearance_m(scenario: Scenario, result: TrialResult) -> float:
    """The recorded reference points' smallest surface distance [m], from the obstacles themselves."""
    return min(min(o.surface_distance_m(x) for o in scenario.obstacles) for x in result.trajectory.x)


def test_the_shadow_map_is_a_trap_for_the_disc_only_and_reaches() -> None:
    scenario = _shadow_map()
    disc, box = scenario.obstacles[:2]
    # the map is what the issue says: from every point of the disc's d_min circle the line to the
    # goal crosses the box's d_min region, and the two are separate (the point fits between them)
    for angle in np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False):
        p = disc.center_world + (0.5 + 0.7) * np.array([math.cos(angle), math.sin(angle)])
        assert box.segment_clearance_m(p, scenario.target) < scenario.d_min
    assert obstacle_gap_m(disc, box) > 2.0 * scenario.d_min
    assert len(set(joined_components(scenario.obstacles, scenario.d_min))) == 5
    result = run_trial(scenario, sim="point")
    assert result.status == "reached"
    assert _replay_clearance_m(scenario, result) >= scenario.d_min - 1e-3
    shortest = visibility_shortest_path_m(scenario.start, scenario.target, scenario.obstacles, scenario.d_min)
    assert shortest is not None
    assert result.metrics["path_length"] / shortest < 1.10


def _u_trap() -> Scenario:
    """A U (opening towards the start) whose mouth two lips narrow to 0.7 m < 2 d_min, the goal
    free inside its pocket: unreachable, so the write-up's rules -- and Bug2's -- go round it for ever."""
    u = concave_shape("u", 1.0, 2.0, np.array([1.0, 0.0]), 0.0)
    lips = tuple(BoxObstacle(np.array([-0.7, side * 0.6]), half_extents_m=np.array([0.15, 0.25]))
                 for side in (1.0, -1.0))
    return Scenario(name="u-trap", seed=0, start=np.array([-3.5, 0.1]), target=np.array([0.1, 0.0]),
                    d_min=0.5, obstacles=(*u, *lips))


@pytest.mark.slow
@pytest.mark.parametrize("sim", ["point", "kinematic", "dynamic"])
def test_a_u_trap_ends_loop_within_one_circuit(sim: str) -> None:
    scenario = _u_trap()
    assert visibility_shortest_path_m(scenario.start, scenario.target, scenario.obstacles,
                                      scenario.d_min) is None      # the visibility graph agrees: no path
    result = run_trial(scenario, sim=sim, max_time=60.0)
    assert result.status == "loop"
    assert result.metrics["time"] < 60.0
    # one circuit, seen from the U's back (inside the followed union): ~2 pi while following; the
    # path is not closed, so the angle seen from another point than the planner's differs a little
    following = result.trajectory.mode == 1
    x = result.trajectory.x[following]
    center = scenario.obstacles[0].center_world
    angles = np.unwrap(np.arctan2(x[:, 1] - center[1], x[:, 0] - center[0]))
    assert abs(abs(angles[-1] - angles[0]) - 2.0 * math.pi) < 0.5
    # round the U's concave corners (near two of its boxes at once) the controlled point keeps
    # d_min - 2 cm and the Husky's body never touches (before issue 25 the dynamic Husky collided here)
    gaps = np.array([[o.surface_distance_m(p) for o in scenario.obstacles] for p in result.trajectory.x])
    assert np.any(np.sum(gaps < scenario.d_min + CORNER_BAND_M, axis=1) >= 2)
    assert float(gaps.min()) >= scenario.d_min - DIP_TOLERANCE_M
    if sim != "point":
        body = min(footprint_clearance_m(footprint_box(pose, HALF_LENGTH_M, HALF_WIDTH_M), o)
                   for pose in result.trajectory.pose[::10] for o in scenario.obstacles)
        assert body > 0.0 and result.metrics["min_clearance_body"] > 0.0


def test_bug2_reports_the_u_trap_unreachable() -> None:
    result = run_trial(_u_trap(), planner="bug2", sim="point", max_time=60.0)
    assert result.status == "loop"


L_CORNER_TIME_S = 9.0
"""Simulated time of the L-corner trial [s]: the Husky passes the inner corner at ~7-8 s (the
pre-issue-25 code at ~5 s); the rest of the way round is not needed."""


def _l_corner() -> Scenario:
    """The issue's concave corner: concave-2d's L (d_min 0.64 m), its arm along the straight line
    at d_min, so the line runs into the inner corner (the unseen L-corner map 0, nearer the L)."""
    turn = 0.18
    inward = np.array([-math.sin(turn), math.cos(turn)])
    boxes = concave_shape("l", 1.21, 2.07, inward * (1.21 - 0.15 - 0.64), turn + math.pi)
    return Scenario(name="l-corner", seed=0, start=np.array([3.2, 0.0]), target=np.array([-4.7, 0.0]),
                    d_min=0.64, obstacles=boxes)


def test_husky_corner_dip_on_an_l_is_within_2_cm_and_its_body_never_touches() -> None:
    # the pre-issue-25 code (ba98ded^) dips 11.4 cm inside d_min here, 8.7 cm of it with both of
    # the L's boxes within d_min + 5 cm (the inner corner), its body 0.125 m from the wall
    scenario = _l_corner()
    result = run_trial(scenario, sim="dynamic", max_time=L_CORNER_TIME_S)
    gaps = np.array([[o.surface_distance_m(p) for o in scenario.obstacles] for p in result.trajectory.x])
    in_corner = np.sum(gaps < scenario.d_min + CORNER_BAND_M, axis=1) >= 2
    assert np.count_nonzero(in_corner) > 0                    # it went through the inner corner
    assert float(gaps.min()) >= scenario.d_min - DIP_TOLERANCE_M
    body = min(footprint_clearance_m(footprint_box(pose, HALF_LENGTH_M, HALF_WIDTH_M), o)
               for pose in result.trajectory.pose[::10] for o in scenario.obstacles)
    assert body > 0.0
    assert result.metrics["min_clearance_body"] > 0.0


def test_side_choice_is_the_shorter_way_round_a_disc() -> None:
    disc = SphereObstacle(np.array([0.0, 0.4]), radius_m=0.5)
    from armbug.core.planar_map import inflated_outline
    ccw, cw = side_lengths_m(np.array([-3.0, 0.0]), np.array([3.0, 0.0]), inflated_outline(disc, 0.5))
    assert ccw < cw          # the disc lies left of the line: below it, counter-clockwise round it, is shorter
    result = run_trial(Scenario(name="disc", seed=0, start=np.array([-3.0, 0.0]), target=np.array([3.0, 0.0]),
                                d_min=0.5, obstacles=(disc,)), sim="point")
    assert result.status == "reached"
    assert float(np.min(result.trajectory.x[:, 1])) < -0.5     # it went below
    assert result.metrics["path_ratio"] < 1.01


def test_joined_components_and_gaps_are_exact() -> None:
    a = BoxObstacle(np.array([0.0, 0.0]), half_extents_m=np.array([1.0, 0.1]))
    b = BoxObstacle(np.array([0.0, 0.0]), half_extents_m=np.array([0.1, 1.0]))      # a cross: no corner inside
    assert obstacle_gap_m(a, b) <= 0.0
    c = SphereObstacle(np.array([0.0, 2.5]), radius_m=0.3)
    assert obstacle_gap_m(b, c) == pytest.approx(2.5 - 1.0 - 0.3)
    assert joined_components((a, b, c), 0.5)[2] != joined_components((a, b, c), 0.5)[0]
    assert len(set(joined_components((a, b, c), 0.6))) == 1


def test_default_time_limit_comes_from_the_map() -> None:
    config = TrialConfig()
    assert time_limit_s(config, 3, 0.8, 0.3) == 30.0                     # the arm's, unchanged
    assert time_limit_s(config, 2, 10.0, 0.5) == pytest.approx(PLANE_TIME_MULTIPLE * 20.0)
    assert time_limit_s(TrialConfig(max_time=7.0), 2, 10.0, 0.5) == 7.0  # an explicit one wins


def test_a_timed_out_trial_prints_no_path_ratio() -> None:
    result = run_trial(make_scenario("concave-2d", 0), sim="point", max_time=2.0)
    assert result.status == "timeout"
    line = result.summary_line()
    assert "path ratio 0" not in line and "no path ratio" in line
    assert "arm" not in line and "body" in line


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_field_2d_is_separate_solvable_and_across_the_line(seed: int) -> None:
    scenario = make_scenario("field-2d", seed)
    obstacles, d_min = scenario.obstacles, scenario.d_min
    assert 4 <= len(obstacles) <= 14 and 0.6 <= d_min <= 0.9
    assert 5.0 <= float(np.linalg.norm(scenario.target - scenario.start)) <= 12.0
    for i, a in enumerate(obstacles):
        for b in obstacles[i + 1:]:
            assert obstacle_gap_m(a, b) > 2.0 * d_min
    assert any(o.segment_clearance_m(scenario.start, scenario.target) < d_min for o in obstacles)
    assert visibility_shortest_path_m(scenario.start, scenario.target, obstacles, d_min) is not None


def test_leaving_for_a_neighbour_never_heads_into_the_region_it_is_in() -> None:
    """field-2d seed 1's box and disc: the Husky followed the box 7.6 mm inside its d_min (its
    tracking error), left, and headed along the tangent to the disc -- through the box's region
    (before: n_box . v = -0.16 m/s, and the dynamic Husky dipped 8.1 cm). Now the barrier pushes
    it out at the barrier rate."""
    box = BoxObstacle(np.array([0.479, 1.878]), half_extents_m=np.array([0.334, 0.397]), yaw_rad=-2.968)
    disc = SphereObstacle(np.array([-1.168, -2.120]), radius_m=0.515)
    d_min, x = 0.885, np.array([1.517, 0.945])
    planner = make_planner("boundary-following", np.array([-3.634, -4.634]), d_min, {"max_speed": 0.5})
    planner.reset(np.random.default_rng(0))
    out = planner.plan(x, (box, disc))
    assert planner.followed == 1                          # it heads for the disc ...
    d_box, n_box = box.distance_and_normal(x)
    assert d_box < d_min
    rate = planner.params.barrier_rate
    assert float(n_box @ out.v_des_world) >= rate * (d_min - d_box) - 1e-3     # ... out of the box's region


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(0.0, 0.3)), min_size=1, max_size=4),
       st.floats(-math.pi, math.pi), st.floats(0.05, 0.5))
def test_barrier_filter_is_the_nearest_command_meeting_every_row(rows: list[tuple[float, float]], heading: float,
                                                                  speed: float) -> None:
    """Against scipy's SLSQP on the same problem (every obstacle outside d_min: v = 0 is feasible)."""
    d_min, rate = 0.5, 10.0
    clearances = [(d_min + excess, (math.cos(angle), math.sin(angle))) for angle, excess in rows]
    v_des = (speed * math.cos(heading), speed * math.sin(heading))
    v = np.array(barrier_filter(v_des, clearances, d_min, rate))
    normals = np.array([n for _, n in clearances])
    bounds = np.array([-rate * (d - d_min) for d, _ in clearances])
    assert np.all(normals @ v >= bounds - 1e-3)      # the slack's share (SLACK_WEIGHT): below 1 mm/s
    reference = minimize(lambda w: float(np.sum((w - np.array(v_des)) ** 2)), np.zeros(2), method="SLSQP",
                         constraints=[{"type": "ineq", "fun": lambda w: normals @ w - bounds}])
    assert np.linalg.norm(v - np.array(v_des)) <= np.linalg.norm(reference.x - np.array(v_des)) + 1e-6
