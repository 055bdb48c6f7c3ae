"""Planners: the boundary-following automaton's geometry and switching rules (pure numpy), and
end-to-end runs in the ideal point simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import armbug
from armbug.core import iiwa
from armbug.core.errors import InputError
from armbug.core.obstacles import PointObstacle
from armbug.planners import Mode, make_planner
from armbug.robots import POINT_BODY_RADIUS_M

SETTINGS = settings(max_examples=80, deadline=None)
D_MIN = 0.2
DT = 1.0 / 240.0
MAX_SPEED = 0.3          # the planners' default EE speed cap [m/s]
GAIN = 8.0               # the default attractive gain [1/s]
CENTER = np.array([-0.4, 0.05, 0.5])
OBSTACLES = [PointObstacle(CENTER.copy())]
GOAL_TOL = 0.005         # trial.GOAL_TOLERANCE_M, restated

unit3 = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: sum(c * c for c in v) > 0.05).map(
    lambda v: np.array(v) / np.linalg.norm(v))


def bf(goal, **params):
    return make_planner("boundary-following", np.asarray(goal, dtype=float), D_MIN, params)


def unit(v):
    return v / np.linalg.norm(v)


def reference_shortest_path(a, b, c, r):
    """Shortest path from a to b outside the open ball (c, r): the design note's formula,
    implemented here independently of armbug.geometry."""
    av, bv = a - c, b - c
    ab = bv - av
    s = min(1.0, max(0.0, -float(av @ ab) / float(ab @ ab)))
    if np.linalg.norm(av + s * ab) >= r:
        return float(np.linalg.norm(ab))
    la, lb = np.linalg.norm(av), np.linalg.norm(bv)
    theta = math.acos(np.clip(av @ bv / (la * lb), -1.0, 1.0))
    return (math.sqrt(la**2 - r**2) + math.sqrt(lb**2 - r**2)
            + r * (theta - math.acos(r / la) - math.acos(r / lb)))


def head_on_path(a, b, c, r):
    """Lookahead 0: straight to the sphere head-on, the great-circle arc to the goal-side tangent
    point, straight to the goal: (a - r) + r (theta - acos(r/b)) + sqrt(b^2 - r^2)."""
    la, lb = np.linalg.norm(a - c), np.linalg.norm(b - c)
    theta = math.acos(np.clip((a - c) @ (b - c) / (la * lb), -1.0, 1.0))
    return (la - r) + r * (theta - math.acos(r / lb)) + math.sqrt(lb**2 - r**2)


# -- entry --------------------------------------------------------------------------------------

@SETTINGS
@given(u=unit3, k=st.floats(0.5, 1.5), g_dir=unit3, g_dist=st.floats(0.25, 1.0))
def test_entry_rule_without_lookahead(u, k, g_dir, g_dist):
    x = CENTER + k * D_MIN * u
    goal = CENTER + g_dist * g_dir
    inward = float(u @ (goal - x))
    assume(abs(k - 1.0) > 1e-9 and abs(inward) > 1e-9)
    planner = bf(goal, lookahead=0.0)
    out = planner.plan(x, OBSTACLES)
    should_enter = k <= 1.0 and inward < 0.0
    assert (out.mode == Mode.FOLLOW_BOUNDARY) == should_enter
    if should_enter:
        np.testing.assert_array_equal(planner.x_tau_world, x)
        np.testing.assert_allclose(out.normal_world, u, atol=1e-12)
    else:
        expected = GAIN * (goal - x)
        speed = np.linalg.norm(expected)
        if speed > MAX_SPEED:
            expected *= MAX_SPEED / speed
        np.testing.assert_allclose(out.v_des_world, expected, atol=1e-12)


def test_inside_d_min_but_heading_outwards_keeps_going_to_goal():
    goal = CENTER + np.array([0.0, 0.5, 0.0])
    ahead = CENTER + np.array([0.0, 0.15, 0.0])     # within d_min, goal straight ahead (outwards)
    behind = CENTER + np.array([0.0, -0.15, 0.0])    # within d_min, goal behind the obstacle
    assert bf(goal, lookahead=0.0).plan(ahead, OBSTACLES).mode == Mode.GO_TO_GOAL
    assert bf(goal, lookahead=0.0).plan(behind, OBSTACLES).mode == Mode.FOLLOW_BOUNDARY


def test_lookahead_enters_before_the_boundary_only_when_the_line_is_blocked():
    goal = CENTER + np.array([0.0, 0.5, 0.0])
    near = CENTER + np.array([0.0, -0.25, 0.0])      # 5 cm outside d_min, line through the centre
    assert bf(goal, lookahead=0.0).plan(near, OBSTACLES).mode == Mode.GO_TO_GOAL
    assert bf(goal, lookahead=0.1).plan(near, OBSTACLES).mode == Mode.FOLLOW_BOUNDARY
    far = CENTER + np.array([0.0, -0.35, 0.0])       # 15 cm outside: beyond the look-ahead
    assert bf(goal, lookahead=0.1).plan(far, OBSTACLES).mode == Mode.GO_TO_GOAL
    passing = CENTER + np.array([0.0, -0.25, 0.25])  # the line to the goal clears d_min
    goal_side = CENTER + np.array([0.0, 0.25, 0.25])
    assert bf(goal_side, lookahead=0.1).plan(passing, OBSTACLES).mode == Mode.GO_TO_GOAL


# -- tangent geometry ---------------------------------------------------------------------------

@SETTINGS
@given(u=unit3, w=unit3, tangent=st.sampled_from(["seed", "goal", "up"]), du=unit3,
       tilt=st.floats(0.0, 0.3), k=st.floats(0.97, 1.03), lookahead=st.sampled_from([0.0, 0.1]))
def test_tangent_is_unit_and_perpendicular_to_normal_while_following(u, w, tangent, du, tilt, k, lookahead):
    goal = CENTER - 0.5 * u + 0.1 * w                 # behind the obstacle as seen from the entry point
    x_entry = CENTER + 0.999 * D_MIN * u
    assume(float(u @ (goal - x_entry)) < -1e-6)
    planner = bf(goal, tangent=tangent, lookahead=lookahead)
    planner.reset(np.random.default_rng(1))
    first = planner.plan(x_entry, OBSTACLES)
    assert first.mode == Mode.FOLLOW_BOUNDARY
    x = CENTER + k * D_MIN * unit(u + tilt * du)      # on or near the d_min sphere
    out = planner.plan(x, OBSTACLES)
    assume(out.mode == Mode.FOLLOW_BOUNDARY)
    n_expected = unit(x - CENTER)
    np.testing.assert_allclose(out.normal_world, n_expected, atol=1e-12)
    assert np.linalg.norm(out.tangent_world) == pytest.approx(1.0, abs=1e-12)
    assert abs(float(out.tangent_world @ out.normal_world)) < 1e-12
    assert abs(float(out.tangent_world @ np.cross(planner.frame_e1_world, planner.frame_e2_world))) < 1e-12
    assert np.linalg.norm(out.v_des_world) <= MAX_SPEED + 1e-12


def test_goal_tangent_turns_towards_a_non_collinear_goal():
    goal = CENTER + np.array([0.3, 0.5, 0.1])
    x = CENTER + D_MIN * unit(np.array([-0.2, -1.0, 0.1]))
    n = unit(x - CENTER)
    assert n @ (goal - x) < 0.0                          # blocked, and not collinear
    out = bf(goal, tangent="goal", lookahead=0.0).plan(x, OBSTACLES)
    assert out.mode == Mode.FOLLOW_BOUNDARY
    assert out.tangent_world @ (goal - x) > 0.0
    # The plane is the one through obstacle, robot and goal.
    assert abs(out.tangent_world @ unit(np.cross(n, goal - x))) < 1e-12


def test_up_tangent_goes_over_the_top_when_collinear():
    x = CENTER + np.array([0.0, -D_MIN, 0.0])          # horizontal approach along +y
    goal = CENTER + np.array([0.0, 0.4, 0.0])
    out = bf(goal, tangent="up", lookahead=0.0).plan(x, OBSTACLES)
    assert out.mode == Mode.FOLLOW_BOUNDARY
    np.testing.assert_allclose(out.tangent_world, [0.0, 0.0, 1.0], atol=1e-12)   # up minus its normal part


def test_up_tangent_turns_the_goal_plane_over_the_top():
    """Off the line the plane is the goal plane, turned over the top even when the short way
    round is underneath."""
    x = CENTER + np.array([0.0, -D_MIN, 0.0])
    goal = CENTER + np.array([0.0, 0.4, -0.05])         # the short way is underneath
    short = bf(goal, tangent="goal", lookahead=0.0).plan(x, OBSTACLES)
    over = bf(goal, tangent="up", lookahead=0.0).plan(x, OBSTACLES)
    np.testing.assert_allclose(over.tangent_world, -short.tangent_world, atol=1e-12)
    assert over.tangent_world[2] > 0.0


def test_up_tangent_breaks_a_vertical_tie_away_from_the_arm():
    """A goal plane across the task plane (tangent horizontal): the turn goes away from the
    shoulder (towards -x here), not towards the base."""
    x = CENTER + np.array([0.0, -D_MIN, 0.0])
    goal = CENTER + np.array([0.05, 0.4, 0.0])          # the short way is towards +x, the arm's side
    short = bf(goal, tangent="goal", lookahead=0.0).plan(x, OBSTACLES)
    over = bf(goal, tangent="up", lookahead=0.0).plan(x, OBSTACLES)
    assert abs(over.tangent_world[2]) < 1e-12
    np.testing.assert_allclose(over.tangent_world, -short.tangent_world, atol=1e-12)
    assert over.tangent_world[0] < 0.0


# -- following with the planner alone (Euler integration) ---------------------------------------

@pytest.mark.parametrize("seed", [0, 3, 11])
def test_following_stays_on_a_great_circle_of_the_d_min_sphere(seed):
    rng = np.random.default_rng(100 + seed)
    u = unit(rng.normal(size=3))
    start, goal = CENTER - 0.45 * u, CENTER + 0.35 * u   # collinear with the obstacle
    planner = bf(goal, tangent="seed", lookahead=0.0)
    planner.reset(np.random.default_rng(seed))
    x = start.copy()
    modes, plane_normals, follow_points = [], [], []
    for _ in range(4000):
        if np.linalg.norm(x - goal) <= GOAL_TOL:
            break
        out = planner.plan(x, OBSTACLES)
        modes.append(int(out.mode))
        if out.mode == Mode.FOLLOW_BOUNDARY:
            plane_normals.append(np.cross(planner.frame_e1_world, planner.frame_e2_world).copy())
            follow_points.append(x.copy())
        x = x + out.v_des_world * DT
    assert np.linalg.norm(x - goal) <= GOAL_TOL
    switches = np.count_nonzero(np.diff(modes))
    assert switches == 2                               # one following episode, no chatter
    assert len(follow_points) > 50
    plane_normals = np.array(plane_normals)
    assert np.all(plane_normals == plane_normals[0])   # fixed at entry: no spiralling
    p = np.array(follow_points)
    plane_distance = np.abs((p - CENTER) @ plane_normals[0])
    assert plane_distance.max() < 1e-3
    radial_error = np.abs(np.linalg.norm(p - CENTER, axis=1) - D_MIN)
    assert radial_error.max() < 2e-3


# -- switching rules ----------------------------------------------------------------------------

GOAL = CENTER + np.array([0.0, 0.5, 0.0])


def _following(entry_offset, **params):
    """A planner that entered boundary following at CENTER + entry_offset."""
    planner = bf(GOAL, lookahead=0.0, **params)
    assert planner.plan(CENTER + np.asarray(entry_offset), OBSTACLES).mode == Mode.FOLLOW_BOUNDARY
    return planner


def _on_sphere_with_clear_shot(s):
    """A point on the d_min sphere where n . (goal - x) = s (goal 0.5 along +y from the centre)."""
    ny = (D_MIN + s) / 0.5
    n = np.array([0.0, ny, math.sqrt(1.0 - ny * ny)])
    x = CENTER + D_MIN * n
    assert n @ (GOAL - x) == pytest.approx(s, abs=1e-12)
    return x


ENTRY_BEHIND = [0.0, -0.99 * D_MIN, 0.0]   # just inside d_min, straight behind the obstacle
ENTRY_DIST = 0.5 + 0.99 * D_MIN             # |x_tau - goal| [m]


@pytest.mark.parametrize("s, leaves", [(-0.001, False), (0.001, True), (0.05, True)])
def test_without_fat_guard_leaves_as_soon_as_the_shot_is_clear(s, leaves):
    planner = _following(ENTRY_BEHIND, fat_guard=0.0)
    x = _on_sphere_with_clear_shot(s)
    assert np.linalg.norm(x - GOAL) < ENTRY_DIST       # progress holds
    assert (planner.plan(x, OBSTACLES).mode == Mode.GO_TO_GOAL) == leaves


@pytest.mark.parametrize("s, leaves", [(0.001, False), (0.01, False), (0.0199, False), (0.0201, True)])
def test_fat_guard_shifts_the_clear_shot_threshold(s, leaves):
    planner = _following(ENTRY_BEHIND, fat_guard=0.02)
    x = _on_sphere_with_clear_shot(s)
    assert np.linalg.norm(x - GOAL) < ENTRY_DIST - 0.02  # progress holds even with the guard
    assert (planner.plan(x, OBSTACLES).mode == Mode.GO_TO_GOAL) == leaves


def test_fat_guard_shifts_the_progress_threshold():
    entry = 0.999 * D_MIN * np.array([0.0, 0.35, math.sqrt(1 - 0.35**2)])   # blocked: n.(g - x) = -0.025
    entry_dist = np.linalg.norm(CENTER + entry - GOAL)
    x = CENTER + 0.07 * np.array([0.0, 0.6, 0.8])
    n = unit(x - CENTER)
    assert n @ (GOAL - x) > 0.1                                     # clear shot either way
    assert entry_dist - 0.02 < np.linalg.norm(x - GOAL) < entry_dist  # progress only without guard
    assert _following(entry, fat_guard=0.0).plan(x, OBSTACLES).mode == Mode.GO_TO_GOAL
    assert _following(entry, fat_guard=0.02).plan(x, OBSTACLES).mode == Mode.FOLLOW_BOUNDARY


def test_progress_alone_is_not_enough():
    planner = _following(ENTRY_BEHIND, fat_guard=0.0)
    x = CENTER + np.array([0.0, 0.0, D_MIN])         # beside the obstacle: nearer the goal ...
    assert np.linalg.norm(x - GOAL) < ENTRY_DIST
    assert unit(x - CENTER) @ (GOAL - x) < 0.0        # ... but the goal is behind the tangent plane
    assert planner.plan(x, OBSTACLES).mode == Mode.FOLLOW_BOUNDARY


def test_clear_shot_alone_is_not_enough():
    entry = 0.999 * D_MIN * np.array([0.0, 0.35, math.sqrt(1 - 0.35**2)])
    entry_dist = np.linalg.norm(CENTER + entry - GOAL)
    x = CENTER + 0.05 * np.array([0.0, 0.5, math.sqrt(0.75)])
    assert unit(x - CENTER) @ (GOAL - x) > 0.1                      # clear shot ...
    assert np.linalg.norm(x - GOAL) > entry_dist                    # ... but no progress
    assert _following(entry, fat_guard=0.0).plan(x, OBSTACLES).mode == Mode.FOLLOW_BOUNDARY


@SETTINGS
@given(u=unit3, eps=st.sampled_from([0.0, 0.01, 0.02]), k=st.floats(0.3, 1.6))
def test_leave_rule_is_progress_and_clear_shot(u, eps, k):
    planner = _following(ENTRY_BEHIND, fat_guard=eps)
    x = CENTER + k * D_MIN * u
    n = u
    progress_margin = (ENTRY_DIST - eps) - np.linalg.norm(x - GOAL)
    shot_margin = float(n @ (GOAL - x)) - eps
    assume(abs(progress_margin) > 1e-9 and abs(shot_margin) > 1e-9)
    leaves = progress_margin > 0 and shot_margin > 0
    assert (planner.plan(x, OBSTACLES).mode == Mode.GO_TO_GOAL) == leaves


def test_planner_parameters_are_validated():
    with pytest.raises(InputError, match="nope"):
        bf(GOAL, nope=1.0)
    with pytest.raises(InputError, match="tangent"):
        bf(GOAL, tangent="sideways")
    with pytest.raises(InputError, match="fat_guard"):
        bf(GOAL, fat_guard=-0.1)
    with pytest.raises(InputError, match="lookahead"):
        bf(GOAL, lookahead="abc")
    with pytest.raises(InputError, match="planner"):
        make_planner("bug3", GOAL, D_MIN)


# -- end to end in the point simulation ---------------------------------------------------------

POINT_CASES = [("seed", 0), ("seed", 1), ("seed", 4), ("wide", 0), ("wide", 2)]


def _scenario(suite, seed):
    return armbug.make_scenario(suite, seed)


@pytest.mark.parametrize("suite, seed", POINT_CASES)
def test_point_boundary_following_reaches_on_a_near_shortest_path(suite, seed):
    sc = _scenario(suite, seed)
    c, r = sc.obstacles[0].center_world, sc.d_min
    result = armbug.run_trial(sc, planner="boundary-following", sim="point")
    traj = result.trajectory
    assert result.status == "reached"
    assert traj.q.shape == (len(traj), 0)
    clearance = np.linalg.norm(traj.x - c, axis=1)
    assert clearance.min() >= r - 3e-3
    assert result.metrics["min_clearance_ee"] == pytest.approx(clearance.min(), abs=1e-12)
    length = float(np.sum(np.linalg.norm(np.diff(traj.x, axis=0), axis=1)))
    assert result.metrics["path_length"] == pytest.approx(length, rel=1e-12)
    shortest = reference_shortest_path(sc.start, sc.target, c, r)
    assert result.metrics["shortest_path"] == pytest.approx(shortest, rel=1e-9)
    # The run stops within GOAL_TOL of the goal: count the rest of the way.
    remaining = float(np.linalg.norm(traj.x[-1] - sc.target))
    assert remaining <= GOAL_TOL
    assert shortest * (1 - 1e-3) <= length + remaining <= 1.02 * shortest


@pytest.mark.parametrize("suite, seed", POINT_CASES)
def test_point_exact_automaton_follows_the_head_on_path(suite, seed):
    sc = _scenario(suite, seed)
    c, r = sc.obstacles[0].center_world, sc.d_min
    if suite == "seed":   # the obstacle is the midpoint: theta = pi
        assert np.allclose(c, 0.5 * (sc.start + sc.target))
    result = armbug.run_trial(sc, planner="boundary-following", sim="point", planner_params={"lookahead": 0.0})
    assert result.status == "reached"
    traj = result.trajectory
    assert result.metrics["min_clearance_ee"] >= r - 3e-3
    remaining = float(np.linalg.norm(traj.x[-1] - sc.target))
    expected = head_on_path(sc.start, sc.target, c, r)
    assert result.metrics["path_length"] + remaining == pytest.approx(expected, rel=0.01)
    assert result.metrics["mode_switches"] == 2


def test_point_up_tangent_detours_over_the_top():
    sc = armbug.seed_scenario(2)
    traj = armbug.run_trial(sc, planner="boundary-following", sim="point").trajectory
    following = traj.mode == int(Mode.FOLLOW_BOUNDARY)
    assert following.any()
    first = int(np.argmax(following))
    assert traj.tangent[first][2] > 0.0
    c = sc.obstacles[0].center_world
    assert traj.x[following][:, 2].max() > c[2] + 0.9 * sc.d_min   # passes above the obstacle


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_baselines_go_to_goal_cuts_through_and_potential_field_deadlocks(seed):
    sc = armbug.seed_scenario(seed)
    d_min = sc.d_min
    g2g = armbug.run_trial(sc, planner="go-to-goal", sim="point")
    # Straight at the goal, so straight at the obstacle (the midpoint): it runs into the point's
    # stand-in body (a POINT_BODY_RADIUS_M ball).
    x = g2g.trajectory.x
    off_line = np.cross(x - sc.start, unit(sc.target - sc.start))
    assert np.abs(off_line).max() < 1e-9
    assert g2g.metrics["min_clearance_ee"] < d_min
    assert g2g.status == "collision"
    assert g2g.metrics["min_clearance_ee"] <= POINT_BODY_RADIUS_M
    pf = armbug.run_trial(sc, planner="potential-field", sim="point")
    assert pf.status == "deadlock"
    assert pf.metrics["min_clearance_ee"] == pytest.approx(d_min, abs=1e-3)
    assert np.linalg.norm(pf.trajectory.x[-1] - sc.target) > 0.1
    bfr = armbug.run_trial(sc, planner="boundary-following", sim="point")
    assert bfr.status == "reached"


@pytest.mark.parametrize("sim", ["kinematic", "dynamic"])
def test_arm_boundary_following_reaches_within_limits(sim):
    """The iiwa under DLS control tracks the point robot's path: same goal, same clearance."""
    sc = armbug.seed_scenario(1)
    arm = armbug.run_trial(sc, planner="boundary-following", sim=sim)
    point = armbug.run_trial(sc, planner="boundary-following", sim="point")
    assert arm.status == "reached"
    m = arm.metrics
    assert m["min_clearance_ee"] >= sc.d_min - 3e-3
    assert m["min_clearance_arm"] == pytest.approx(float(np.nanmin(arm.trajectory.d_arm)), rel=1e-12)
    assert 0.0 < m["min_clearance_arm"] <= m["min_clearance_ee"]    # the EE point lies inside link 6
    assert m["max_joint_speed_ratio"] <= 1.0
    peak = np.max(np.abs(arm.trajectory.qd) / iiwa.JOINT_SPEED_LIMIT_RAD_S)
    assert m["max_joint_speed_ratio"] == pytest.approx(peak, rel=1e-12)
    assert m["path_length"] == pytest.approx(point.metrics["path_length"], rel=0.01)
    np.testing.assert_allclose(arm.trajectory.x[0], sc.start, atol=1e-4)     # IK accuracy


# -- determinism --------------------------------------------------------------------------------

def _same(r1, r2):
    t1, t2 = r1.trajectory, r2.trajectory
    return (np.array_equal(t1.x, t2.x) and np.array_equal(t1.q, t2.q) and np.array_equal(t1.mode, t2.mode)
            and np.array_equal(t1.qd, t2.qd))


@pytest.mark.parametrize("sim, noise", [("point", 0.0), ("point", 0.005), ("kinematic", 0.0),
                                        ("kinematic", 0.005)])
def test_same_seed_gives_bit_identical_trajectories(sim, noise):
    sc = armbug.seed_scenario(5)
    kwargs = {"planner": "boundary-following", "sim": sim, "noise": noise}
    if sim == "kinematic":
        kwargs["max_time"] = 1.5          # enough to enter following; keeps the test quick
    first = armbug.run_trial(sc, **kwargs)
    second = armbug.run_trial(sc, **kwargs)
    assert len(first.trajectory) > 100
    assert np.count_nonzero(first.trajectory.mode == int(Mode.FOLLOW_BOUNDARY)) > 100   # covers following
    assert _same(first, second)
    if sim == "kinematic":
        assert first.trajectory.q.shape == (len(first.trajectory), 7)


def test_different_seeds_with_noise_give_different_trajectories():
    sc = armbug.seed_scenario(5)
    a = armbug.run_trial(sc, sim="point", noise=0.005, seed=1)
    b = armbug.run_trial(sc, sim="point", noise=0.005, seed=2)
    assert a.seed == 1 and b.seed == 2
    n = min(len(a.trajectory), len(b.trajectory))
    assert not np.array_equal(a.trajectory.x[:n], b.trajectory.x[:n])


def test_seed_tangent_plane_depends_on_the_trial_seed():
    sc = armbug.seed_scenario(0)
    params = {"tangent": "seed", "lookahead": 0.0}
    runs = [armbug.run_trial(sc, sim="point", planner_params=params, seed=s) for s in (0, 0, 1)]
    assert np.array_equal(runs[0].trajectory.x, runs[1].trajectory.x)
    assert not np.array_equal(runs[0].trajectory.tangent, runs[2].trajectory.tangent)


@pytest.mark.parametrize("name", ["boundary-following", "bug2", "boundary-following-smooth", "arm-aware"])
def test_given_clearances_give_the_same_plan(name: str) -> None:
    """A planner handed the obstacles' distance and normal at x (the trial's record computes
    them) plans exactly as when it computes them itself, step by step along a clutter run."""
    from armbug.core.scenario import make_scenario

    scenario = make_scenario("clutter", 2)
    own, given_ = (make_planner(name, scenario.target, scenario.d_min) for _ in range(2))
    own.reset(np.random.default_rng(0))
    given_.reset(np.random.default_rng(0))
    x = scenario.start.copy()
    modes = set()
    for _ in range(400):
        clearances = [o.distance_and_normal_floats(x.tolist()) for o in scenario.obstacles]
        a, b = own.plan(x, scenario.obstacles), given_.plan(x, scenario.obstacles, clearances)
        np.testing.assert_array_equal(a.v_des_world, b.v_des_world)
        assert a.mode == b.mode
        modes.add(int(a.mode))
        x = x + a.v_des_world / 240.0
    assert modes == {int(Mode.GO_TO_GOAL), int(Mode.FOLLOW_BOUNDARY)}       # both branches ran
