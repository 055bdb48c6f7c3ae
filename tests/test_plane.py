"""The 2-D variant: one tangent rule for both dimensions, concave boundary following, loop
detection, the unicycle controller, the wheeled robots, the 2-D files, suites and yardstick."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import armbug
from armbug.cli import main
from armbug.control.diff_drive import DiffDriveController
from armbug.core import husky
from armbug.core.errors import InputError
from armbug.core.geometry import shortest_path_around_ball_m
from armbug.core.obstacles import BoxObstacle, Obstacle, PointObstacle, SphereObstacle
from armbug.core.planar import unicycle_step
from armbug.core.scenario import Scenario, make_scenario
from armbug.core.scenario_2d import concave_shape
from armbug.core.yardstick import planar_shortest_path_m, visibility_shortest_path_m
from armbug.planners import Mode, Planner, PlannerOutput, make_planner
from armbug.planners.boundary_following import BoundaryFollowingPlanner

DT = 1.0 / 240.0
D_MIN = 1.0
SPEED = 0.5
SETTINGS = settings(max_examples=60, deadline=None)
FOLLOW_SETTINGS = settings(max_examples=25, deadline=None)
"""For the properties that integrate a whole boundary-following trial per example (~0.2 s each)."""
PLANNER_DIR = Path(armbug.__file__).parent / "planners"


def _euler(planner: Planner, x: np.ndarray, obstacles: Sequence[Obstacle], steps: int, goal: np.ndarray,
           tol: float = 0.005) -> tuple[np.ndarray, list[PlannerOutput]]:
    """Integrate the planner alone (the ideal point): positions, outputs."""
    xs, outs = [x.copy()], list[PlannerOutput]()
    for _ in range(steps):
        if np.linalg.norm(x - goal) <= tol or planner.gave_up:
            break
        out = planner.plan(x, obstacles)
        outs.append(out)
        x = x + out.v_des_world * DT
        xs.append(x.copy())
    return np.array(xs), outs


# -- one planner, two dimensions, no cross product ----------------------------------------------

def test_no_cross_product_in_the_planners() -> None:
    for path in PLANNER_DIR.glob("*.py"):
        text = path.read_text()
        assert "np.cross" not in text and "cross3" not in text, path.name


@pytest.mark.parametrize("dim", [2, 3])
def test_one_planner_class_reaches_round_a_point_in_both_dimensions(dim: int) -> None:
    start, goal = np.zeros(dim), np.zeros(dim)
    start[0], goal[0] = -3.0, 3.0
    obstacles = [PointObstacle(np.zeros(dim))]
    params = BoundaryFollowingPlanner.Params(max_speed=SPEED, lookahead=3.0)   # 3-D: the plane's look-ahead too
    planner = BoundaryFollowingPlanner(goal, D_MIN, params)
    planner.reset(np.random.default_rng(dim))
    xs, outs = _euler(planner, start, obstacles, 20000, goal)
    assert np.linalg.norm(xs[-1] - goal) <= 0.005
    assert Mode.FOLLOW_BOUNDARY in {o.mode for o in outs}
    clearance = np.linalg.norm(xs, axis=1)
    assert clearance.min() >= D_MIN - 1e-3
    shortest = shortest_path_around_ball_m(start, goal, np.zeros(dim), D_MIN)
    assert np.sum(np.linalg.norm(np.diff(xs, axis=0), axis=1)) / shortest < 1.01   # the look-ahead's tangent path


@FOLLOW_SETTINGS
@given(angle=st.floats(0.0, 2.0 * math.pi), offset=st.floats(-0.3, 0.3), seed=st.integers(0, 50))
def test_2d_tangent_is_orthogonal_continuous_and_keeps_its_side(angle: float, offset: float, seed: int) -> None:
    """Round a disc: |t| = 1, t . n = 0, t changes little per step, and the side -- the sign of
    n x t, i.e. of the 2-D determinant -- never changes while following."""
    direction = np.array([math.cos(angle), math.sin(angle)])
    side = np.array([-direction[1], direction[0]])
    start, goal = -3.0 * direction + offset * side, 3.0 * direction
    obstacles = [SphereObstacle(np.zeros(2), radius_m=0.3)]
    planner = make_planner("boundary-following", goal, D_MIN, {"max_speed": SPEED})
    planner.reset(np.random.default_rng(seed))
    _, outs = _euler(planner, start, obstacles, 6000, goal)
    following = [o for o in outs if o.mode == Mode.FOLLOW_BOUNDARY]
    assert len(following) > 20
    tangents = np.array([np.asarray(o.tangent_world) for o in following])
    normals = np.array([np.asarray(o.normal_world) for o in following])
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=1), 1.0, atol=1e-12)
    assert np.max(np.abs(np.sum(tangents * normals, axis=1))) < 1e-12
    sides = np.sign(normals[:, 0] * tangents[:, 1] - normals[:, 1] * tangents[:, 0])
    assert np.all(sides == sides[0])
    assert np.max(np.linalg.norm(np.diff(tangents, axis=0), axis=1)) < 0.05


def test_3d_tangent_is_todays_longitudinal_rule() -> None:
    """In 3-D the rule is (e1 x e2) x n: the same vector as the plane-normal cross product."""
    goal = np.array([0.0, 0.4, 0.05])
    x = np.array([0.0, -0.2, 0.0])
    planner = make_planner("boundary-following", goal, 0.2, {"tangent": "goal", "lookahead": 0.0})
    out = planner.plan(x, [PointObstacle(np.zeros(3))])
    n = x / np.linalg.norm(x)
    p = np.cross(n, goal - x)
    expected = np.cross(p / np.linalg.norm(p), n)
    np.testing.assert_allclose(np.asarray(out.tangent_world), expected / np.linalg.norm(expected), atol=1e-12)


def test_collinear_2d_side_is_seeded() -> None:
    goal, start = np.array([3.0, 0.0]), np.array([-3.0, 0.0])
    sides = set()
    for seed in range(12):
        planner = make_planner("boundary-following", goal, D_MIN, {"max_speed": SPEED})
        planner.reset(np.random.default_rng(seed))
        xs, _ = _euler(planner, start, [PointObstacle(np.zeros(2))], 3000, goal)
        sides.add(float(np.sign(xs[np.argmin(np.abs(xs[:, 0])), 1])))
    assert sides == {-1.0, 1.0}


# -- concave obstacles and loops ----------------------------------------------------------------

def _u_scenario() -> Scenario:
    shape = concave_shape("u", 2.0, 2.6, np.array([0.0, 0.0]), 0.0)
    return Scenario("u", None, np.array([-4.5, 0.1]), np.array([4.5, 0.0]), D_MIN, shape)


def test_boundary_following_round_a_u_reaches_and_others_are_trapped() -> None:
    sc = _u_scenario()
    bf = armbug.run_trial(sc, sim="point", max_time=90.0)
    assert bf.status == "reached"
    assert bf.metrics["min_clearance_ee"] >= D_MIN - 0.01
    assert np.min(bf.trajectory.x[:, 0]) < -1.5       # it went into the U's pocket first ...
    assert np.max(np.abs(bf.trajectory.x[:, 1])) > 2.0  # ... and out round an arm
    assert armbug.run_trial(sc, planner="go-to-goal", sim="point").status == "collision"
    assert armbug.run_trial(sc, planner="potential-field", sim="point", max_time=60.0).status != "reached"


def test_a_return_to_the_hit_point_is_a_loop() -> None:
    """The goal inside a closed ring of boxes: the write-up's rules would circle for ever."""
    h, w = 3.0, 0.15
    ring = (BoxObstacle(np.array([h, 0.0]), half_extents_m=np.array([w, h + w])),
            BoxObstacle(np.array([-h, 0.0]), half_extents_m=np.array([w, h + w])),
            BoxObstacle(np.array([0.0, h]), half_extents_m=np.array([h + w, w])),
            BoxObstacle(np.array([0.0, -h]), half_extents_m=np.array([h + w, w])))
    sc = Scenario("ring", None, np.array([-6.0, 0.3]), np.zeros(2), D_MIN, ring)
    result = armbug.run_trial(sc, sim="point", max_time=200.0)
    assert result.status == "loop"
    assert result.metrics["time"] < 150.0


# -- the unicycle controller ---------------------------------------------------------------------

@SETTINGS
@given(yaw=st.floats(-math.pi, math.pi), vx=st.floats(-0.5, 0.5), vy=st.floats(-0.5, 0.5))
def test_feedback_linearisation_tracks_within_its_bound(yaw: float, vx: float, vy: float) -> None:
    """One step of the exact unicycle moves the reference point by v_ref dt up to the bound
    (|v| + b |w|) |w| dt^2 / 2, and within the limits the command is not scaled."""
    drive = DiffDriveController(husky.REFERENCE_AHEAD_M, husky.MAX_SPEED_M_S, husky.MAX_YAW_RATE_RAD_S)
    pose = np.array([0.3, -0.2, yaw])
    v_ref = np.array([vx, vy])
    u = drive.command(pose, v_ref)
    assert abs(u[0]) <= husky.MAX_SPEED_M_S + 1e-12 and abs(u[1]) <= husky.MAX_YAW_RATE_RAD_S + 1e-12
    moved = drive.reference_point(unicycle_step(pose, u, DT)) - drive.reference_point(pose)
    scale = 1.0 if np.linalg.norm(v_ref) < 1e-12 else float(np.linalg.norm(u) / np.linalg.norm(
        np.array([math.cos(yaw) * vx + math.sin(yaw) * vy,
                  (-math.sin(yaw) * vx + math.cos(yaw) * vy) / husky.REFERENCE_AHEAD_M])))
    bound = (abs(u[0]) + husky.REFERENCE_AHEAD_M * abs(u[1])) * abs(u[1]) * DT * DT / 2.0
    assert np.linalg.norm(moved - scale * v_ref * DT) <= bound + 1e-12
    if np.linalg.norm(v_ref) <= husky.PLANNER_SPEED_M_S:
        assert scale == pytest.approx(1.0, abs=1e-9)      # the default speed cap needs no scaling


def test_kinematic_unicycle_follows_the_point_robot() -> None:
    sc = make_scenario("seed-2d", 2)
    point = armbug.run_trial(sc, sim="point")
    uni = armbug.run_trial(sc, sim="kinematic")
    assert point.status == uni.status == "reached"
    assert uni.metrics["path_ratio"] == pytest.approx(point.metrics["path_ratio"], abs=0.01)
    assert uni.metrics["min_clearance_body"] > 0.0


def test_husky_in_pybullet_reaches_without_touching(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", "--suite", "seed-2d", "--seed", "1", "--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "reached" and result["robot"]["name"] == "husky" and result["sim"] == "dynamic"
    assert 0.0 < result["min_clearance_body"] < result["min_clearance_ee"]
    assert result["path_ratio"] <= 1.05
    with np.load(out / "trajectory.npz") as traj:
        assert traj["x"].shape[1] == 2 and traj["pose"].shape[1] == 3 and traj["u"].shape[1] == 2
        assert traj["q"].shape[1] == 0 and traj["qd"].shape[1] == 0
        assert np.max(np.abs(traj["u"][:, 0])) <= husky.MAX_SPEED_M_S + 1e-12
        assert np.max(np.abs(traj["u"][:, 1])) <= husky.MAX_YAW_RATE_RAD_S + 1e-12


# -- files, suites, robot choice, yardstick ------------------------------------------------------

@pytest.mark.parametrize("changes, field", [
    ({"obstacles": [{"type": "box", "center": [0, 0], "half_extents": [0.2, 0.2], "orientation": [0, 0, 0, 1]}]},
     "obstacles[0].orientation"),
    ({"obstacles": [{"type": "point", "center": [0, 0, 0]}]}, "obstacles[0].center"),
    ({"obstacles": [{"type": "box", "center": [0, 0], "half_extents": [0.2, 0.2], "yaw": "x"}]},
     "obstacles[0].yaw"),
    ({"target": [3.0, 0.0, 0.0]}, "start"),
])
def test_2d_scenario_validation_names_the_field(changes: dict[str, Any], field: str) -> None:
    data = {"start": [-3.0, 0.0], "target": [3.0, 0.0], "d_min": 1.0,
            "obstacles": [{"type": "sphere", "center": [0.0, 0.0], "radius": 0.3}], **changes}
    with pytest.raises(InputError) as info:
        Scenario.from_dict(data)
    assert info.value.field == field


def test_a_robot_that_does_not_fit_the_dimension_is_bad_input(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    assert main(["run", "--suite", "seed-2d", "--robot", "iiwa", "--sim", "point", "--out", str(out)]) == 2
    assert main(["run", "--suite", "seed", "--robot", "husky", "--sim", "point", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("robot" in line for line in err)
    assert not out.exists()


@pytest.mark.parametrize("suite", ["seed-2d", "clutter-2d", "concave-2d"])
def test_2d_suites_are_seeded_planar_and_round_trip(suite: str) -> None:
    a, b = make_scenario(suite, 7), make_scenario(suite, 7)
    assert a == b and a.dim == 2 and a != make_scenario(suite, 8)
    assert Scenario.from_dict(json.loads(a.to_json())) == a
    assert planar_shortest_path_m(a.start, a.target, a.obstacles, a.d_min) is not None


def test_visibility_graph_agrees_with_the_closed_form_round_a_disc() -> None:
    start, target, center = np.array([-4.0, 0.2]), np.array([4.0, -0.1]), np.zeros(2)
    exact = shortest_path_around_ball_m(start, target, center, 1.3)
    graph = visibility_shortest_path_m(start, target, (SphereObstacle(center, radius_m=0.3),), 1.0)
    assert graph is not None
    assert exact * (1.0 - 1e-3) <= graph <= exact     # inscribed polygon: a little shorter, never longer


def test_visibility_graph_round_a_wall_is_tangent_arc_segment_arc_tangent() -> None:
    """A thin wall across the line: over its top, round the two d_min arcs of its corners,
    computed here by hand."""
    half_x, half_y, r = 0.1, 2.0, 1.0
    wall = BoxObstacle(np.zeros(2), half_extents_m=np.array([half_x, half_y]))
    start, target = np.array([-4.0, 0.0]), np.array([4.0, 0.0])
    to_corner = np.array([-half_x, half_y]) - start
    a = float(np.linalg.norm(to_corner))
    arc = math.acos(float(-to_corner @ np.array([0.0, 1.0])) / a) - math.acos(r / a)
    exact = 2.0 * (math.sqrt(a * a - r * r) + r * arc) + 2.0 * half_x
    graph = visibility_shortest_path_m(start, target, (wall,), r)
    assert graph is not None
    assert exact * (1.0 - 1e-3) <= graph <= exact


def test_husky_build_failure_leaks_no_pybullet_client(monkeypatch: pytest.MonkeyPatch) -> None:
    import pybullet as pb

    from armbug.robots import husky as husky_sim

    opened: list[int] = []
    real_connect = pb.connect

    def connect(*args: Any, **kwargs: Any) -> int:
        cid = int(real_connect(*args, **kwargs))
        opened.append(cid)
        return cid

    def broken_body(*args: Any, **kwargs: Any) -> int:
        raise RuntimeError("no body")

    monkeypatch.setattr(husky_sim.pb, "connect", connect)
    monkeypatch.setattr(husky_sim, "create_obstacle_body", broken_body)
    scenario = make_scenario("seed-2d", 0)
    with pytest.raises(RuntimeError, match="no body"):
        husky_sim.HuskySimulation(scenario.obstacles, scenario.start, scenario.target)
    assert len(opened) == 1
    assert not pb.isConnected(physicsClientId=opened[0])


def test_smooth_boundary_following_runs_in_the_plane() -> None:
    scenario = make_scenario("seed-2d", 0)
    planner = make_planner("boundary-following-smooth", scenario.target, scenario.d_min)
    planner.reset(np.random.default_rng(0))
    x, dt, closest = scenario.start.copy(), 1.0 / 240.0, math.inf
    for _ in range(int(60.0 / dt)):
        out = planner.plan(x, scenario.obstacles)
        assert out.v_des_world.shape == (2,)
        x = x + out.v_des_world * dt
        closest = min(closest, min(o.surface_distance_m(x) for o in scenario.obstacles))
        if np.linalg.norm(x - scenario.target) < 0.01:
            break
    assert np.linalg.norm(x - scenario.target) < 0.01
    assert closest > scenario.d_min - 1e-3
