"""The clutter and moving suites, and boundary following round spheres and boxes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armbug import Scenario, run_trial
from armbug.core.obstacles import BoxObstacle, SphereObstacle
from armbug.core.scenario import (
    CLUTTER_COUNT,
    CLUTTER_D_MIN_M,
    MOVING_CROSSING_SPEED_M_S,
    clutter_scenario,
    make_scenario,
    moving_scenario,
    seed_scenario,
)


@pytest.mark.parametrize("seed", range(0, 40, 3))
def test_clutter_is_solvable_by_construction(seed):
    sc = clutter_scenario(seed)
    assert CLUTTER_COUNT[0] <= len(sc.obstacles) <= CLUTTER_COUNT[1]
    assert sc.d_min == CLUTTER_D_MIN_M
    assert all(isinstance(o, (SphereObstacle, BoxObstacle)) for o in sc.obstacles)
    reach = [o.bounding_radius_m + sc.d_min for o in sc.obstacles]
    for i, a in enumerate(sc.obstacles):
        for p in (sc.start, sc.target):
            assert np.linalg.norm(p - a.center_world) > reach[i]
            assert a.surface_distance_m(p) > sc.d_min
        for j in range(i + 1, len(sc.obstacles)):
            assert np.linalg.norm(a.center_world - sc.obstacles[j].center_world) > reach[i] + reach[j]
    # at least one obstacle blocks the straight line (sampled independently)
    line = sc.start + np.linspace(0, 1, 400)[:, None] * (sc.target - sc.start)
    assert min(min(o.surface_distance_m(x) for o in sc.obstacles) for x in line) < sc.d_min


def test_clutter_is_deterministic_and_round_trips():
    a, b = clutter_scenario(5), clutter_scenario(5)
    assert a == b
    assert Scenario.from_dict(json.loads(a.to_json())) == a
    assert clutter_scenario(6) != a


@pytest.mark.parametrize("seed", range(5))
def test_moving_sphere_crosses_the_midpoint_on_time(seed):
    sc = moving_scenario(seed)
    (sphere,) = sc.obstacles
    assert isinstance(sphere, SphereObstacle) and sphere.moving
    axis = (sc.target - sc.start) / np.linalg.norm(sc.target - sc.start)
    assert abs(float(sphere.velocity_world @ axis)) < 1e-12          # crosses the line squarely
    assert sphere.velocity_world[0] == 0.0                           # within x = -0.4: never at the base
    midpoint = 0.5 * (sc.start + sc.target)
    t_cross = np.linalg.norm(midpoint - sc.start) / MOVING_CROSSING_SPEED_M_S
    np.testing.assert_allclose(sphere.center_world + t_cross * sphere.velocity_world, midpoint, atol=1e-12)
    assert make_scenario("moving", seed) == sc


def test_the_simulation_moves_the_obstacle():
    sc = moving_scenario(0)
    result = run_trial(sc, sim="point", max_time=1.0)
    # the planner saw the obstacle where it was: the recorded EE clearance equals the
    # distance to the sphere moved by velocity * t
    sphere = sc.obstacles[0]
    traj = result.trajectory
    expected = [np.linalg.norm(x - (sphere.center_world + t * sphere.velocity_world)) - sphere.radius_m
                for t, x in zip(traj.t, traj.x)]
    np.testing.assert_allclose(traj.d_ee, expected, atol=1e-9)


def _scenario_with(obstacle, d_min=0.1, base=None):
    base = seed_scenario(0) if base is None else base
    return Scenario(name="shape", seed=0, start=base.start, target=base.target, d_min=d_min,
                    obstacles=(obstacle,))


@pytest.mark.parametrize("tangent", ["up", "goal", "seed"])
@pytest.mark.parametrize("make", [
    lambda c: SphereObstacle(c, radius_m=0.08),
    lambda c: BoxObstacle(c, half_extents_m=np.array([0.06, 0.09, 0.05])),
    lambda c: BoxObstacle(c, half_extents_m=np.array([0.05, 0.1, 0.04]),
                          quat_xyzw=np.array([0.2, -0.3, 0.1, 0.927]) / np.linalg.norm([0.2, -0.3, 0.1, 0.927])),
])
def test_boundary_following_goes_round_spheres_and_boxes(make, tangent):
    base = seed_scenario(0)
    obstacle = make(0.5 * (base.start + base.target))
    sc = _scenario_with(obstacle)
    result = run_trial(sc, sim="point", planner_params={"tangent": tangent})
    assert result.status == "reached"
    assert result.metrics["min_clearance_ee"] >= sc.d_min - 0.005
    assert result.metrics["mode_switches"] == 2                       # one following episode, then the goal
    # the path is no shorter than the straight line and not absurdly long
    straight = np.linalg.norm(sc.target - sc.start)
    assert straight - 0.006 <= result.metrics["path_length"] <= 1.6 * straight


def test_sphere_path_is_the_analytic_shortest_one():
    """Round a sphere of radius r with clearance d_min the yardstick is the ball r + d_min."""
    base = seed_scenario(1)
    sc = _scenario_with(SphereObstacle(0.5 * (base.start + base.target), radius_m=0.08), base=base)
    result = run_trial(sc, sim="point")
    assert result.metrics["shortest_path"] is not None
    assert 0.99 <= result.metrics["path_ratio"] <= 1.02


def test_box_has_no_closed_form_yardstick():
    base = seed_scenario(0)
    sc = _scenario_with(BoxObstacle(0.5 * (base.start + base.target), half_extents_m=np.full(3, 0.05)))
    result = run_trial(sc, sim="point")
    assert result.metrics["shortest_path"] is None and result.metrics["path_ratio"] is None


@pytest.mark.parametrize("seed", [0, 1])
def test_clutter_point_robot_reaches_and_keeps_d_min(seed):
    sc = clutter_scenario(seed)
    result = run_trial(sc, sim="point")
    assert result.status == "reached"
    assert result.metrics["min_clearance_ee"] >= sc.d_min - 0.005


def test_following_hands_over_to_an_obstacle_met_head_on():
    """Follow obstacle 0 until its boundary path runs into obstacle 1's d_min sphere: the
    planner switches to following obstacle 1, and never enters either d_min sphere."""
    from armbug.core.obstacles import PointObstacle
    from armbug.planners import Mode, make_planner

    d_min = 0.1
    goal = np.array([0.0, 0.0, -0.5])
    a = PointObstacle(np.array([0.0, 0.0, 0.0]))
    b = PointObstacle(np.array([0.0, 0.17, 0.0]))            # beside a, in the way round it
    planner = make_planner("boundary-following", goal, d_min, {"tangent": "seed", "lookahead": 0.0})
    planner.reset(np.random.default_rng(0))
    planner.rotation = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])   # R z = +y: turn to b
    x = np.array([0.0, 0.0, 0.5])
    followed = set()
    for _ in range(4000):
        out = planner.plan(x, [a, b])
        if out.mode == Mode.FOLLOW_BOUNDARY:
            followed.add(planner.followed)
        x = x + out.v_des_world / 240.0
        assert min(a.surface_distance_m(x), b.surface_distance_m(x)) >= d_min - 0.005
        if np.linalg.norm(x - goal) < 0.005:
            break
    assert followed == {0, 1}
    assert np.linalg.norm(x - goal) < 0.005
