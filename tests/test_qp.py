"""Whole-arm QP controller: constraint rows against finite differences, limits, safe stops."""

from __future__ import annotations

import numpy as np
import pytest

from armbug import run_trial, seed_scenario, wide_scenario
from armbug.control import ControlInput, make_controller
from armbug.control.qp import QpController, QpParams
from armbug.core import iiwa
from armbug.core.obstacles import Obstacle, PointObstacle, SphereObstacle
from armbug.robots import ArmSimulation
from armbug.robots.ik import raise_arm_clearance, solve_position_ik

FD_STEP_RAD = 1e-3


def _distance(sim: ArmSimulation, q: np.ndarray, link: int, obstacle_index: int) -> float:
    sim.reset(q)
    return min(p.distance_m for p in sim.arm_proximities(5.0)
               if p.link_index == link and p.obstacle_index == obstacle_index)


@pytest.mark.parametrize("obstacle", [PointObstacle(np.array([-0.25, 0.05, 0.75])),
                                      SphereObstacle(np.array([-0.2, -0.1, 0.6]), radius_m=0.05)])
def test_constraint_rows_are_the_distance_gradient(obstacle: Obstacle) -> None:
    """Each row of G (G qd <= h) is -d'(q) for its link-obstacle pair: checked against central
    finite differences of PyBullet's distance, one joint at a time."""
    controller = QpController(QpParams(arm_clearance=0.1, influence_margin=1.0))   # constrain every link
    rng = np.random.default_rng(7)
    sim = ArmSimulation([obstacle], mode="kinematic")
    with sim:
        for _ in range(3):
            q = iiwa.HOME_Q_RAD + rng.uniform(-0.4, 0.4, iiwa.NUM_JOINTS)
            sim.reset(q)
            proximities = [p for p in sim.arm_proximities(5.0) if p.link_index >= 0]
            inp = ControlInput(q, sim.ee_jacobian_world(), np.zeros(3), sim.timestep_s, proximities,
                               sim.point_jacobians_at_world, [np.zeros(3)])
            g_rows, h = controller.constraint_rows(inp)
            assert g_rows.shape == (len(proximities), iiwa.NUM_JOINTS) and h.shape == (len(proximities),)
            checked = 0
            for row, prox in zip(g_rows, proximities):
                if prox.distance_m < 0.03:
                    continue                  # the closest feature may switch within the FD step
                grad = np.zeros(iiwa.NUM_JOINTS)
                for j in range(iiwa.NUM_JOINTS):
                    dq = np.zeros(iiwa.NUM_JOINTS)
                    dq[j] = FD_STEP_RAD
                    grad[j] = (_distance(sim, q + dq, prox.link_index, 0)
                               - _distance(sim, q - dq, prox.link_index, 0)) / (2 * FD_STEP_RAD)
                np.testing.assert_allclose(-row, grad, atol=2e-3)
                checked += 1
            assert checked >= 4


def test_qp_step_respects_speed_limits_and_clearance_rate() -> None:
    """A huge v_des: the answer stays within the joint speed limits and every clearance
    constraint holds to the solver's tolerance (up to the bounded slack)."""
    controller = QpController()
    obstacle = PointObstacle(np.array([-0.3, 0.0, 0.55]))
    sim = ArmSimulation([obstacle], mode="kinematic")
    with sim:
        sim.reset(iiwa.HOME_Q_RAD)
        proximities = sim.arm_proximities(5.0)
        inp = ControlInput(iiwa.HOME_Q_RAD, sim.ee_jacobian_world(), np.array([5.0, -5.0, 5.0]),
                           sim.timestep_s, proximities, sim.point_jacobians_at_world, [np.zeros(3)])
        out = controller.compute(inp)
        g_rows, h = controller.constraint_rows(inp)
    assert not out.safe_stop
    speed_ratio = np.abs(out.qd_rad_s) / iiwa.JOINT_SPEED_LIMIT_RAD_S
    assert np.all(speed_ratio <= 1.0 + 1e-9)
    assert speed_ratio.max() >= 0.9                    # a huge v_des drives some joint to its limit
    assert h.size > 0                                  # links within the influence margin: constrained
    margin = g_rows @ out.qd_rad_s - out.slack - h
    assert np.all(margin <= 1e-6)
    assert margin.max() >= -1e-6                       # some clearance row is active: it shaped qd
    assert 0.0 <= out.slack <= controller.params.slack_max + 1e-9


def test_unconstrained_qp_matches_regularised_least_squares() -> None:
    """No obstacle nearby and a small v_des: the QP's answer is (J^T J + lambda I)^-1 J^T v."""
    controller = QpController()
    sim = ArmSimulation([PointObstacle(np.array([3.0, 3.0, 3.0]))], mode="kinematic")
    with sim:
        sim.reset(iiwa.HOME_Q_RAD)
        jac = sim.ee_jacobian_world()
        v = np.array([0.01, -0.02, 0.015])
        out = controller.compute(ControlInput(iiwa.HOME_Q_RAD, jac, v, sim.timestep_s, sim.arm_proximities(5.0),
                                              sim.point_jacobians_at_world, [np.zeros(3)]))
    lam = controller.params.regularisation
    expected = np.linalg.solve(jac.T @ jac + lam * np.eye(iiwa.NUM_JOINTS), jac.T @ v)
    np.testing.assert_allclose(out.qd_rad_s, expected, atol=1e-6)


def test_impossible_clearance_is_a_safe_stop_not_an_exception() -> None:
    """A link already deep inside d_s with the allowed slack too small: infeasible -> qd = 0."""
    controller = QpController(QpParams(arm_clearance=0.5, slack_max=0.0))
    sim = ArmSimulation([PointObstacle(np.array([-0.3, 0.0, 0.55]))], mode="kinematic")
    with sim:
        sim.reset(iiwa.HOME_Q_RAD)
        inp = ControlInput(iiwa.HOME_Q_RAD, sim.ee_jacobian_world(), np.array([0.1, 0.0, 0.0]),
                           sim.timestep_s, sim.arm_proximities(5.0), sim.point_jacobians_at_world, [np.zeros(3)])
        out = controller.compute(inp)
    assert out.safe_stop and "infeasible" in out.reason
    np.testing.assert_array_equal(out.qd_rad_s, np.zeros(iiwa.NUM_JOINTS))
    assert controller.safe_stops == 1


def test_trial_with_no_way_round_ends_in_safe_stops_and_a_deadlock() -> None:
    """An arm clearance no configuration can give: the trial records safe stops and why,
    ends (deadlock), and raises nothing."""
    result = run_trial(seed_scenario(0), sim="kinematic", controller="qp",
                       controller_params={"arm_clearance": 0.45, "slack_max": 0.0})
    assert result.status == "deadlock"
    assert result.metrics["safe_stops"] > 0
    assert "infeasible" in result.metrics["safe_stop_reason"]
    traj = result.trajectory
    stopped = np.flatnonzero(traj.safe_stop[:-1])
    assert stopped.size > 0
    # kinematic sim: the velocity recorded after a safe-stop step is the command, zero
    np.testing.assert_array_equal(traj.qd[stopped + 1], 0.0)


def test_qp_keeps_the_whole_arm_clear_where_dls_does_not() -> None:
    """Seed 3 with the write-up's random tangent plane: DLS sweeps a link through the obstacle
    point; the QP keeps every link >= d_s - 1 cm and still reaches."""
    scenario = seed_scenario(3)
    dls = run_trial(scenario, sim="kinematic", controller="dls", planner_params={"tangent": "seed"})
    qp = run_trial(scenario, sim="kinematic", controller="qp", planner_params={"tangent": "seed"})
    assert dls.status == "collision"
    assert qp.status == "reached"
    assert qp.metrics["min_clearance_arm"] >= 0.09
    assert qp.metrics["min_clearance_ee"] >= scenario.d_min - 0.03
    assert qp.metrics["max_joint_speed_ratio"] <= 1.0


def test_raise_arm_clearance_keeps_the_ee_and_clears_the_links() -> None:
    """wide-1's plain IK start has link 4 about 2 cm from the obstacle point; the null-space
    search brings every link past 0.1 m while the end effector stays within 0.1 mm."""
    scenario = wide_scenario(1)
    sim = ArmSimulation(scenario.obstacles, mode="kinematic")
    with sim:
        q0 = solve_position_ik(sim, scenario.start, "start")
        sim.reset(q0)
        before = min(p.distance_m for p in sim.arm_proximities(5.0) if 0 <= p.link_index < iiwa.EE_LINK_INDEX)
        q1 = raise_arm_clearance(sim, q0, scenario.start, 0.11)
        sim.reset(q1)
        after = min(p.distance_m for p in sim.arm_proximities(5.0) if 0 <= p.link_index < iiwa.EE_LINK_INDEX)
        assert np.linalg.norm(sim.ee_position_world() - scenario.start) <= 1e-4
    assert before < 0.05
    assert after >= 0.1
    assert np.all(q1 > iiwa.JOINT_LOWER_RAD) and np.all(q1 < iiwa.JOINT_UPPER_RAD)


def test_qp_trials_are_deterministic() -> None:
    a = run_trial(seed_scenario(1), sim="kinematic", controller="qp")
    b = run_trial(seed_scenario(1), sim="kinematic", controller="qp")
    np.testing.assert_array_equal(a.trajectory.q, b.trajectory.q)


def test_unknown_controller_parameter_is_bad_input() -> None:
    from armbug import InputError

    with pytest.raises(InputError, match="qp.nope"):
        make_controller("qp", {"nope": 1.0})
    with pytest.raises(InputError, match="controller"):
        make_controller("mpc")
    with pytest.raises(InputError, match="arm_clearance"):
        QpParams(arm_clearance=float("nan"))




def _step_input(sim: ArmSimulation, q: np.ndarray, d_min: float | None = None) -> ControlInput:
    sim.reset(q)
    x = sim.ee_position_world()
    return ControlInput(q, sim.ee_jacobian_world(), np.array([0.0, 0.3, -0.1]), sim.timestep_s,
                        proximity_batch=sim.arm_proximity_arrays(5.0),
                        obstacle_velocities=[o.velocity_world for o in sim.obstacles],
                        ee_clearances=[o.distance_and_normal(x) for o in sim.obstacles], d_min=d_min,
                        ee_angular_jacobian=sim.ee_angular_jacobian_world(), ee_position_world=x)


def test_link_clearance_fast_rows_match_the_point_jacobians_and_finite_differences() -> None:
    """The rows from the EE's linear and angular Jacobians equal n^T J_p from the per-point
    Jacobians, and -row is the distance gradient (central differences of PyBullet's distance)."""
    from armbug.control.constraints import LinkClearance, RowBuffer

    obstacle = SphereObstacle(np.array([-0.2, -0.1, 0.6]), radius_m=0.05)
    clearance = LinkClearance(0.1, 0.02, 1.0, 0.5)
    rng = np.random.default_rng(3)
    sim = ArmSimulation([obstacle], mode="kinematic")
    with sim:
        for _ in range(3):
            q = iiwa.HOME_Q_RAD + rng.uniform(-0.4, 0.4, iiwa.NUM_JOINTS)
            fast, slow = RowBuffer(iiwa.NUM_JOINTS, 2), RowBuffer(iiwa.NUM_JOINTS)
            inp = _step_input(sim, q)
            clearance.add_rows(inp, fast)                 # also grows the buffer past 2 rows
            inp.ee_angular_jacobian = None
            inp.point_jacobians = sim.point_jacobians_at_world
            clearance.add_rows(inp, slow)
            np.testing.assert_allclose(fast.rows()[0], slow.rows()[0], atol=1e-12)
            np.testing.assert_allclose(fast.rows()[1], slow.rows()[1], atol=1e-12)
            arrays = inp.proximity_arrays()
            assert arrays is not None
            links, _, distance, _, _ = arrays
            kept = [(int(link), d) for link, d in zip(links, distance) if link >= 0]
            assert fast.count == len(kept) >= 4
            for row, (link, d) in zip(fast.rows()[0], kept):
                if d < 0.03:
                    continue
                grad = np.array([(_distance(sim, q + e, link, 0) - _distance(sim, q - e, link, 0))
                                 / (2 * FD_STEP_RAD) for e in np.eye(iiwa.NUM_JOINTS) * FD_STEP_RAD])
                np.testing.assert_allclose(-row, grad, atol=2e-3)


def test_daqp_direct_and_the_qpsolvers_fallback_agree() -> None:
    """The same steps solved by daqp directly and through qpsolvers give the same command."""
    obstacle = PointObstacle(np.array([-0.3, 0.0, 0.55]))
    direct, fallback = QpController(QpParams()), QpController(QpParams())
    from armbug.control.solvers import QpsolversSolver
    fallback._solver = QpsolversSolver("daqp")
    rng = np.random.default_rng(5)
    sim = ArmSimulation([obstacle], mode="kinematic")
    with sim:
        for _ in range(5):
            inp = _step_input(sim, iiwa.HOME_Q_RAD + rng.uniform(-0.3, 0.3, iiwa.NUM_JOINTS), d_min=0.2)
            a, b = direct.compute(inp), fallback.compute(inp)
            assert a.safe_stop == b.safe_stop
            np.testing.assert_allclose(a.qd_rad_s, b.qd_rad_s, atol=1e-7)
    assert len(direct.counters.solve_times_s) == 5 and direct.counters.safe_stops == 0


def test_qp_takes_its_limits_from_the_robot_spec() -> None:
    """A spec with half the speed limits halves the QP's bounds (no module globals)."""
    from dataclasses import replace

    slow = replace(iiwa.IIWA14, joint_speed_limit_rad_s=iiwa.JOINT_SPEED_LIMIT_RAD_S / 2)
    controller = QpController(spec=slow)
    sim = ArmSimulation([PointObstacle(np.array([-0.3, 0.0, 0.55]))], mode="kinematic")
    with sim:
        inp = _step_input(sim, iiwa.HOME_Q_RAD)
        inp.v_des_world = np.array([0.0, 50.0, 0.0])
        qd = controller.compute(inp).qd_rad_s
    assert np.all(np.abs(qd) <= slow.joint_speed_limit_rad_s + 1e-9)
    assert np.max(np.abs(qd) / slow.joint_speed_limit_rad_s) > 0.9


@pytest.mark.parametrize("seed", range(5))
def test_fit_capsule_holds_every_vertex(seed: int) -> None:
    """Random elongated point clouds: every point lies at least the pad inside its capsule."""
    from armbug.robots.link_capsules import fit_capsule

    rng = np.random.default_rng(seed)
    points = rng.normal(size=(500, 3)) * np.array([0.02, 0.05, 0.15]) @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    a, b, radius = fit_capsule(points, pad_m=0.002)
    d = b - a
    t = np.clip((points - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
    gap = radius - np.linalg.norm(points - (a + t[:, None] * d), axis=1)
    assert gap.min() == pytest.approx(0.002, abs=1e-9)     # inside by the pad, and tight


def test_qp_with_the_capsule_model_keeps_the_mesh_clearance() -> None:
    """Seed trials with the default (capsule) QP: the mesh-measured arm clearance stays above
    0.09 m with arm_clearance 0.1, and every trial reaches."""
    for seed in range(3):
        result = run_trial(seed_scenario(seed), controller="qp", controller_params={"arm_clearance": 0.1})
        assert result.status == "reached"
        assert result.metrics["min_clearance_arm"] >= 0.09


def test_compute_writes_the_cost_rows_and_bounds_of_the_constraints() -> None:
    """The solve's workspace holds exactly what the constraint objects say: its rows are
    `constraint_rows` (link and EE rows, fused with the cost into one product), P = J^T J +
    lambda I, q = -J^T v_des, and the bounds are the speed limits intersected with the
    position dampers (independently computed here)."""
    from armbug.control.limits import POSITION_DAMPER_GAIN_1_S, POSITION_MARGIN_RAD, SPEED_LIMIT_SAFETY
    from armbug.core.obstacles import BoxObstacle

    obstacles = [SphereObstacle(np.array([-0.3, 0.15, 0.55]), radius_m=0.05),
                 BoxObstacle(np.array([-0.25, -0.2, 0.7]), half_extents_m=np.array([0.04, 0.05, 0.03]))]
    from armbug.control.qp import CostAndRowStack
    from armbug.control.solvers import QpWorkspace

    params = QpParams(influence_margin=0.5)
    controller = QpController(params)
    controller._stack = CostAndRowStack(iiwa.NUM_JOINTS, capacity=2)       # both must grow
    controller._workspace = QpWorkspace(iiwa.NUM_JOINTS + 1, capacity=2)
    rng = np.random.default_rng(2)
    sim = ArmSimulation(obstacles, mode="kinematic")
    n = iiwa.NUM_JOINTS
    with sim:
        for _ in range(4):
            q = np.clip(iiwa.HOME_Q_RAD + rng.uniform(-0.6, 0.6, n), iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD)
            sim.reset(q)
            x = sim.ee_position_world()
            inp = ControlInput(q, sim.ee_jacobian_world(), rng.normal(size=3), sim.timestep_s,
                               proximity_batch=sim.capsule_proximity_arrays(controller.proximity_radius_m()),
                               obstacle_velocities=[rng.normal(size=3) * 0.1 for _ in obstacles],
                               ee_clearances=[o.distance_and_normal(x) for o in obstacles], d_min=0.5,
                               ee_angular_jacobian=sim.ee_angular_jacobian_world(), ee_position_world=x)
            controller.compute(inp)
            g_rows, h = controller.constraint_rows(inp)
            assert 3 <= h.size
            views = controller._workspace.views(h.size)
            np.testing.assert_allclose(views.g, g_rows, atol=1e-14)
            np.testing.assert_allclose(views.h, h, atol=1e-15)
            np.testing.assert_array_equal(views.a[:, n], -1.0)                  # the slack column
            jac = inp.ee_jacobian
            np.testing.assert_allclose(controller._p_mat[:n, :n], jac.T @ jac + params.regularisation * np.eye(n),
                                       atol=1e-14)
            np.testing.assert_allclose(controller._q_vec[:n], -jac.T @ inp.v_des_world, atol=1e-14)
            rate = min(POSITION_DAMPER_GAIN_1_S, 1.0 / sim.timestep_s)
            speed = iiwa.JOINT_SPEED_LIMIT_RAD_S * SPEED_LIMIT_SAFETY
            low = np.maximum(-speed, np.minimum(-rate * (q - iiwa.JOINT_LOWER_RAD - POSITION_MARGIN_RAD), 0.0))
            high = np.minimum(speed, np.maximum(rate * (iiwa.JOINT_UPPER_RAD - POSITION_MARGIN_RAD - q), 0.0))
            np.testing.assert_allclose(controller._workspace.lb, [*low, 0.0], atol=1e-12)
            np.testing.assert_allclose(controller._workspace.ub, [*high, params.slack_max], atol=1e-12)


def test_self_rows_on_floats_equal_the_array_path_bit_for_bit() -> None:
    """SelfClearance's float path (mesh rows, the EE's Jacobians given) writes the same rows as the
    array path through point_jacobians (the Avoider's and the trial's formula), to the last bit and
    the sign of zero, on random Jacobians, points, normals and link pairs (either link first)."""
    from armbug.control.base import ControlInput
    from armbug.control.constraints import RowBuffer, SelfClearance

    rng = np.random.default_rng(7)
    n = 7
    counts = tuple(range(1, n + 1))
    moving = np.array((*counts, 0))
    for _ in range(300):
        jac, axes, x_ee = rng.normal(size=(3, n)), rng.normal(size=(3, n)), rng.normal(size=3)

        def point_jacobians(links: np.ndarray, points: np.ndarray, jac: np.ndarray = jac, axes: np.ndarray = axes,
                            x_ee: np.ndarray = x_ee) -> np.ndarray:
            r = np.asarray(points) - x_ee
            ax, ay, az = axes
            rx, ry, rz = r[:, 0:1], r[:, 1:2], r[:, 2:3]
            cross = np.stack((ay * rz - az * ry, az * rx - ax * rz, ax * ry - ay * rx), axis=1)
            moves = np.arange(n)[None, :] < moving[np.asarray(links, dtype=int)][:, None]
            out: np.ndarray = (jac[None] + cross) * moves[:, None, :]
            return out

        rows_in = []
        for _ in range(int(rng.integers(1, 4))):
            a, b = (int(k) for k in rng.choice(np.arange(-1, n), size=2, replace=False))
            normal = rng.normal(size=3)
            rows_in.append((a, b, float(rng.uniform(0.0, 0.02)),
                            *rng.normal(size=6).tolist(), *(normal / np.linalg.norm(normal)).tolist()))
        written = []
        for link_joint_count in (None, counts):
            inp = ControlInput(np.zeros(n), jac, np.zeros(3), 1 / 240, self_rows=rows_in,
                               point_jacobians=point_jacobians)
            inp.ee_angular_jacobian, inp.ee_position_world = axes, x_ee
            buffer = RowBuffer(n, link_joint_count=counts)
            SelfClearance(0.01, 0.02, 0.5, link_joint_count).add_rows(inp, buffer)
            g, h = buffer.rows()
            written.append((g.copy(), h.copy()))
        (g_arrays, h_arrays), (g_floats, h_floats) = written
        assert np.array_equal(g_arrays, g_floats) and np.array_equal(h_arrays, h_floats)
        assert np.array_equal(np.signbit(g_arrays), np.signbit(g_floats))


def test_a_self_row_is_left_out_only_when_no_qd_in_the_box_makes_it_bind() -> None:
    """With the speed box known (the QP's default bounds), SelfClearance's float path leaves out a
    row only when max |g qd| over the box -- computed here from the array path's full row -- is
    below its h; rows it keeps are the array path's. Random arms and pairs, normals along p_a - p_b
    or tilted off it (the bound on the shared joints' entries must hold either way)."""
    from armbug.control.base import ControlInput
    from armbug.control.constraints import RowBuffer, SelfClearance

    rng = np.random.default_rng(11)
    n, counts = 7, tuple(range(1, 8))
    box = rng.uniform(0.5, 2.5, n)
    left_out = kept = 0
    for _ in range(400):
        jac, axes, x_ee = rng.normal(size=(3, n)), rng.normal(size=(3, n)), rng.normal(size=3)
        axes /= np.linalg.norm(axes, axis=0)
        a, b = (int(k) for k in rng.choice(np.arange(-1, n), size=2, replace=False))
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        distance = float(rng.uniform(0.0, 0.03))
        on_b = rng.normal(size=3) * 0.3
        on_a = on_b + distance * normal + rng.choice([0.0, 1e-3]) * rng.normal(size=3)
        row_in = [(a, b, distance, *on_a.tolist(), *on_b.tolist(), *normal.tolist())]
        written = []
        for speed_box in (None, box.tolist()):
            inp = ControlInput(np.zeros(n), jac, np.zeros(3), 1 / 240, self_rows=row_in,
                               point_jacobians=lambda links, points: np.zeros((len(links), 3, n)))
            inp.ee_angular_jacobian, inp.ee_position_world = axes, x_ee
            self_clearance = SelfClearance(0.01, 0.02, 0.5, counts)
            self_clearance.speed_box_rad_s = speed_box
            buffer = RowBuffer(n, link_joint_count=counts)
            self_clearance.add_rows(inp, buffer)
            g, h = buffer.rows()
            written.append((g.copy(), h.copy()))
        (g_all, h_all), (g_box, h_box) = written
        if h_all.size and not h_box.size:
            left_out += 1
            assert float(np.abs(g_all[0]) @ box) < h_all[0]
        elif h_all.size:
            kept += 1
            assert np.array_equal(g_all, g_box) and np.array_equal(h_all, h_box)
    assert left_out >= 10 and kept >= 10


def test_daqp_direct_equals_daqp_solve_bit_for_bit() -> None:
    """daqp's C entry point through control.daqp_direct gives daqp.solve's x, exitflag and working
    set (`sense`, which daqp keeps between calls) to the last bit, on random QPs of the controller's
    shape (7 joints + the slack, 0-12 rows, some infeasible), called in sequence on one workspace
    as the controller calls it."""
    import daqp

    from armbug.control.daqp_direct import DaqpDirect
    from armbug.control.solvers import QpWorkspace

    direct = DaqpDirect.load()
    assert direct is not None, "the installed daqp's structs are the ones daqp_direct knows"
    rng = np.random.default_rng(2)
    n = 7
    spaces = [QpWorkspace(n + 1), QpWorkspace(n + 1)]
    p_mats, q_vecs = [np.zeros((n + 1, n + 1)) for _ in spaces], [np.zeros(n + 1) for _ in spaces]
    flags = set()
    for _ in range(400):
        m = int(rng.integers(0, 13))
        jac = rng.normal(size=(3, n))
        g = rng.normal(size=(m, n))
        h = rng.normal(scale=0.3, size=m)
        limit = rng.uniform(0.5, 2.0, size=n)
        answers = []
        for space, p_mat, q_vec, solve in zip(spaces, p_mats, q_vecs, ("wrapper", "direct")):
            p_mat[:n, :n] = jac.T @ jac + 1e-3 * np.eye(n)
            p_mat[n, n] = 1e4
            q_vec[:n] = -jac.T @ rng.normal(size=3) if solve == "wrapper" else q_vec[:n]
            space.reserve(m)
            views = space.views(m)
            views.g[:], views.h[:] = g, h
            space.lb_qd[:], space.ub_qd[:] = -limit, limit
            space.lb[n], space.ub[n] = 0.0, 0.05
            args = (p_mat, q_vec, views.a, views.upper, views.lower, views.sense)
            if solve == "wrapper":
                z, _, exitflag, _ = daqp.solve(*args)
            else:
                q_vec[:] = q_vecs[0]
                found = direct.solve(*args)
                assert found is not None
                z, exitflag = found
            answers.append((np.array(z), exitflag, views.sense.copy()))
        (z_w, flag_w, sense_w), (z_d, flag_d, sense_d) = answers
        assert flag_w == flag_d
        assert np.array_equal(z_w, z_d, equal_nan=True) and np.array_equal(sense_w, sense_d)
        flags.add(flag_w)
    assert 1 in flags and any(f <= 0 for f in flags)           # solved and infeasible ones both met
    strided = np.zeros((2 * (n + 1), n + 1))[::2]
    assert direct.solve(strided, q_vecs[0], *args[2:]) is None  # not daqp's layout: left to daqp.solve
