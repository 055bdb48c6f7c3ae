"""The Avoider (armbug's stack for the user's own control loop) against the PyBullet trial.

Its kinematics and Jacobians against PyBullet's and finite differences, its capsule pairs
against the trial's capsule query, its fitted capsules against the fit, and a plain numpy
loop `q += qd dt` against `armbug run --sim kinematic` (status and path length). Building
and stepping it loads no PyBullet and no matplotlib."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pinocchio")

import armbug  # noqa: E402
from armbug.avoider import Avoider, robot_model  # noqa: E402
from armbug.core import iiwa  # noqa: E402
from armbug.core.errors import InputError  # noqa: E402
from armbug.core.scenario import Scenario, make_scenario  # noqa: E402

TRIAL_STATUS_AS_AVOIDER = {"loop": "stalled", "timeout": None}
"""The trial's status in the Avoider's words (a timeout is the caller's loop running out)."""
PATH_LENGTH_TOL_M = 1e-3


def _random_q(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD)


def _numpy_loop(av: Avoider, scenario: Scenario, max_steps: int) -> tuple[str | None, float, np.ndarray]:
    """The user's loop: reset, q += qd dt until a status or `max_steps` calls of `step`; the
    status, the EE path length [m] and the start configuration [rad]."""
    av.reset(scenario.target, scenario.obstacles, np.zeros(7))
    q = q_start = av.solve_ik(scenario.start)
    obstacles = [o.clone() for o in scenario.obstacles]        # the loop moves its own copies
    x_prev, length = None, 0.0
    for _ in range(max_steps):
        out = av.step(q, obstacles)
        if x_prev is not None:
            length += float(np.linalg.norm(out.x - x_prev))
        x_prev = out.x
        if out.status is not None:
            return out.status, length, q_start
        q = q + out.qd * av.dt
        for obstacle in obstacles:
            obstacle.advance(av.dt)
    return None, length, q_start


def test_building_and_stepping_loads_no_pybullet_or_matplotlib() -> None:
    code = ("import sys, numpy as np, armbug\n"
            "s = armbug.seed_scenario(3)\n"
            "av = armbug.Avoider(d_min=s.d_min)\n"
            "av.reset(s.target, [armbug.Sphere(np.array([-0.5, 0.1, 0.5]), radius_m=0.05), *s.obstacles], "
            "np.array([0, -0.6, 0, 1.4, 0, -0.9, 0.0]))\n"
            "out = av.step(np.array([0, -0.6, 0, 1.4, 0, -0.9, 0.0]))\n"
            "assert out.status is None and out.qd.shape == (7,)\n"
            "import json; print(json.dumps([m for m in ('pybullet', 'matplotlib') if m in sys.modules]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []


def test_stored_capsules_are_the_fit() -> None:
    from armbug.robots import ArmSimulation
    from armbug.robots.link_capsules import link_capsules

    sim = ArmSimulation([])
    try:
        fitted = link_capsules(sim.client_id, sim.robot_id)
    finally:
        sim.close()
    stored = robot_model("iiwa").capsules
    assert len(fitted) == len(stored) == iiwa.NUM_JOINTS
    for fit_link, stored_link in zip(fitted, stored):
        for (a, b, r), (sa, sb, sr) in zip(fit_link, stored_link):
            assert a.tolist() == sa.tolist() and b.tolist() == sb.tolist() and r == sr


def test_kinematics_match_pybullet_and_finite_differences() -> None:
    from armbug.robots import ArmSimulation

    scenario = make_scenario("clutter", 11)
    av = Avoider(d_min=scenario.d_min)
    av.reset(scenario.target, scenario.obstacles, iiwa.HOME_Q_RAD)
    sim = ArmSimulation(scenario.obstacles, "kinematic")
    rng = np.random.default_rng(2024)
    eps = 1e-6
    try:
        for _ in range(5):
            q = _random_q(rng)
            sim.reset(q)
            av.arm.update(q)
            x = av.arm.ee_position_world()
            np.testing.assert_allclose(x, sim.ee_position_world(), atol=1e-12)
            np.testing.assert_allclose(av.arm.ee_jacobian_world(), sim.ee_jacobian_world(), atol=1e-12)
            np.testing.assert_allclose(av.arm.ee_angular_jacobian_world(), sim.ee_angular_jacobian_world(), atol=1e-12)
            jac = av.arm.ee_jacobian_world().copy()
            fd = np.empty((3, 7))
            for j in range(7):
                dq = np.zeros(7)
                dq[j] = eps
                av.arm.update(q + dq)
                plus = av.arm.ee_position_world()
                av.arm.update(q - dq)
                fd[:, j] = (plus - av.arm.ee_position_world()) / (2 * eps)
            np.testing.assert_allclose(jac, fd, atol=1e-8)
            av.arm.update(q)
            # the capsule pairs are the trial's capsule query's (same coal shapes and model)
            rows = av.arm.proximity_rows(10.0)
            sim_rows = sim.capsule_proximity_rows(10.0)
            assert len(rows) == len(sim_rows) == 7 * len(scenario.obstacles)
            np.testing.assert_allclose(np.array(rows), np.array(sim_rows), atol=1e-12)
            # link point Jacobians against PyBullet's own
            links, points = np.array([r[0] for r in rows], dtype=int), np.array([r[3:6] for r in rows])
            np.testing.assert_allclose(av.arm.point_jacobians_at_world(links, points),
                                       np.array([sim.point_jacobian_world(int(k), _in_link(sim, int(k), p))
                                                 for k, p in zip(links, points)]), atol=1e-7)
    finally:
        sim.close()


def _in_link(sim: object, link: int, point_world: np.ndarray) -> list[float]:
    """A world point in a link's URDF frame (PyBullet's link state)."""
    from armbug.robots._pybullet import pb

    state = pb.getLinkState(sim.robot_id, link, computeForwardKinematics=True,  # type: ignore[attr-defined]
                            physicsClientId=sim.client_id)  # type: ignore[attr-defined]
    rotation = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
    return list(rotation.T @ (point_world - np.array(state[4])))


@pytest.mark.slow
@pytest.mark.parametrize(("suite", "seed", "planner", "controller", "max_time_s"), [
    ("seed", 23, "boundary-following", "qp", 10.0),
    ("clutter", 31, "boundary-following", "qp", 10.0),
    ("seed", 37, "bug2", "dls", 10.0),
    ("clutter", 37, "go-to-goal", "dls", 10.0),
    ("workcell-moving", 3, "boundary-following", "qp", 2.0),     # moving obstacles, passed to every step
])
def test_numpy_loop_gives_the_kinematic_trial(suite: str, seed: int, planner: str, controller: str,
                                              max_time_s: float) -> None:
    """Same status, path length within 1 mm. A trial that ends in a collision (the DLS does
    not keep the links clear) is compared over its own steps: the caller's simulator, not the
    Avoider (which sees capsules, not meshes), sees the touch."""
    scenario = make_scenario(suite, seed)
    result = armbug.run_trial(scenario, planner=planner, sim="kinematic", controller=controller, seed=seed,
                              max_time=max_time_s)
    av = Avoider(planner=planner, controller=controller, d_min=scenario.d_min, seed=seed)
    collided = result.status == "collision"
    steps = len(result.trajectory.t) if collided else int(math.ceil(max_time_s / av.dt)) + 1
    status, length, q_start = _numpy_loop(av, scenario, steps)
    assert result.q_start is not None and np.array_equal(q_start, result.q_start)   # armbug run's own start
    assert status == (None if collided else TRIAL_STATUS_AS_AVOIDER.get(result.status, result.status))
    assert abs(length - result.metrics["path_length"]) < PATH_LENGTH_TOL_M


def test_commands_keep_the_joint_speed_limits() -> None:
    scenario = make_scenario("seed", 5)
    for controller in ("qp", "dls"):
        av = Avoider(controller=controller, d_min=scenario.d_min, planner_params={"max_speed": 2.0})
        av.reset(scenario.target, scenario.obstacles, iiwa.HOME_Q_RAD)
        q = iiwa.HOME_Q_RAD.copy()
        for _ in range(40):
            out = av.step(q)
            assert np.all(np.abs(out.qd) <= iiwa.JOINT_SPEED_LIMIT_RAD_S + 1e-9)
            q = q + out.qd * av.dt


def test_obstacles_passed_to_step_replace_the_old_ones() -> None:
    q = iiwa.HOME_Q_RAD.copy()
    av = Avoider()
    av.reset([-0.5, 0.3, 0.4], [armbug.Sphere(np.array([-0.6, 0.0, 0.9]), radius_m=0.05)], q)
    far = av.step(q)
    moved = armbug.Sphere(np.array([-0.62, 0.0, 0.62]), radius_m=0.05, velocity_world=np.array([0.0, 0.0, 0.1]))
    near = av.step(q, [moved])
    assert near.ee_clearance < far.ee_clearance
    assert near.ee_clearance == pytest.approx(float(np.linalg.norm(near.x - moved.center_world)) - 0.05)
    assert near.arm_clearance < far.arm_clearance
    boxed = av.step(q, [armbug.Box(np.array([-0.62, 0.3, 0.62]), half_extents_m=np.full(3, 0.05)),
                        armbug.Point(np.array([0.3, 0.3, 0.3]))])
    assert len(av.obstacles) == 2 and math.isfinite(boxed.arm_clearance)


def test_torque_is_inverse_dynamics() -> None:
    from armbug.robots.dynamics import ArmDynamics

    dyn, av = ArmDynamics(), Avoider()
    rng = np.random.default_rng(7)
    q, qd, qdd = _random_q(rng), rng.uniform(-1, 1, 7), rng.uniform(-3, 3, 7)
    expected = dyn.mass_matrix(q) @ qdd + dyn.bias_torque(q, qd)           # CRBA + RNEA(qdd = 0)
    np.testing.assert_allclose(av.torque(q, qd, qdd), expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"planner": "nope"}, "planner"), ({"controller": "nope"}, "controller"), ({"robot": "ur5"}, "robot"),
    ({"planner": "arm-aware"}, "planner"), ({"d_min": -1.0}, "d_min"), ({"dt": 0.0}, "dt"),
    ({"controller_params": {"link_model": "mesh"}}, "qp.link_model"), ({"seed": -1}, "seed"),
    ({"controller_params": {"self_collision": "yes"}}, "qp.self_collision"),
    ({"planner_params": {"max_speed": -1}}, None),
])
def test_bad_construction_raises_input_error(kwargs: dict[str, object], field: str | None) -> None:
    with pytest.raises(InputError) as err:
        Avoider(**kwargs)  # type: ignore[arg-type]
    if field is not None:
        assert err.value.field == field


def test_bad_step_input_raises_input_error() -> None:
    av = Avoider()
    with pytest.raises(InputError):
        av.step(np.zeros(7))                       # before reset
    av.reset([-0.5, 0.3, 0.4], [], np.zeros(7))
    for bad, field in ((np.zeros(6), "q"), ([0.0] * 6 + [math.nan], "q")):
        with pytest.raises(InputError) as err:
            av.step(bad)
        assert err.value.field == field and "q" in str(err.value)
    with pytest.raises(InputError) as err:
        av.reset([0.0, 0.0], [], np.zeros(7))
    assert err.value.field == "target"


def test_q_outside_the_joint_limits_raises_input_error_naming_the_joint() -> None:
    """A q beyond a joint's limit by more than the round-off tolerance is bad input, in reset and
    in step; the field names the joint's index and the message its name and limits. Within the
    tolerance it is accepted, and the command only moves that joint back inside."""
    from armbug.avoider.avoider import JOINT_LIMIT_TOLERANCE_RAD

    av = Avoider()
    names = av.robot.spec.joint_names
    q = iiwa.HOME_Q_RAD.copy()
    av.reset([-0.5, 0.3, 0.4], [], q)
    for j, beyond in ((3, iiwa.JOINT_UPPER_RAD[3] + 0.1), (0, iiwa.JOINT_LOWER_RAD[0] - 1e-5)):
        bad = q.copy()
        bad[j] = beyond
        for call in (av.step, lambda q_bad: av.reset([-0.5, 0.3, 0.4], [], q_bad)):
            with pytest.raises(InputError) as err:
                call(bad)
            assert err.value.field == f"q[{j}]" and names[j] in str(err.value) and "limits" in str(err.value)
    edge = q.copy()
    edge[5] = iiwa.JOINT_UPPER_RAD[5] + 0.5 * JOINT_LIMIT_TOLERANCE_RAD
    av.reset([-0.5, 0.3, 0.4], [], edge)
    out = av.step(edge)
    assert out.status is None and out.qd[5] <= 0.0


def test_observe_then_step_computes_the_kinematics_once(count_kinematics) -> None:
    """`observe(q)` then `step(q)` at the same q runs Pinocchio's kinematics once; moving the
    obstacles (or q) makes the next call recompute, and its clearances are the moved ones'."""
    scenario = make_scenario("clutter", 2)
    av = Avoider(d_min=scenario.d_min)
    q = iiwa.HOME_Q_RAD.copy()
    av.reset(scenario.target, scenario.obstacles, q)
    calls = count_kinematics(av)
    x, ee_clearance, arm_clearance = av.observe(q)
    out = av.step(q)
    assert len(calls) == 1
    np.testing.assert_array_equal(out.x, x)
    assert (out.ee_clearance, out.arm_clearance) == (ee_clearance, arm_clearance)
    moved = [o.clone() for o in scenario.obstacles]
    for o in moved:
        o.center_world = o.center_world + np.array([0.0, 0.0, 0.05])
    _, _, arm_moved = av.observe(q, moved)
    assert len(calls) == 2 and arm_moved != arm_clearance
    fresh = Avoider(d_min=scenario.d_min)
    fresh.reset(scenario.target, moved, q)
    assert fresh.observe(q)[2] == arm_moved


def test_step_keeps_no_per_step_history() -> None:
    """An endless loop must not grow memory: the QP records no solve time per step inside the
    Avoider (the trial still does), and the row masks' cache stays bounded."""
    from armbug.control.constraints import MASK_CACHE_SIZE

    scenario = make_scenario("clutter", 4)
    av = Avoider(d_min=scenario.d_min)
    av.reset(scenario.target, scenario.obstacles, np.zeros(7))
    q = av.solve_ik(scenario.start)
    av.reset(scenario.target, scenario.obstacles, q)
    for _ in range(200):
        out = av.step(q)
        q = q + out.qd * av.dt
    assert av.controller.solve_times_s == []
    assert 0 < len(av.controller._rows._masks) <= MASK_CACHE_SIZE
