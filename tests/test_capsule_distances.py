"""The capsule model's distances from Pinocchio + coal: conservative against the meshes, the same
model as the PyBullet capsule client, the gradient of the rows built from them, moving
obstacles followed; the rows path and the one-pass joint bounds equal the general ones."""

from __future__ import annotations

import numpy as np
import pytest

from armbug.control import ControlInput
from armbug.control.constraints import JointBox, JointPositionLimit, JointSpeedLimit, LinkClearance, RowBuffer
from armbug.core import iiwa
from armbug.core.obstacles import BoxObstacle, Obstacle, PointObstacle, SphereObstacle
from armbug.core.proximity import pair_table_arrays
from armbug.robots import ArmSimulation
from armbug.robots.capsule_distances import pinocchio_available

needs_pinocchio = pytest.mark.skipif(not pinocchio_available(), reason="needs the dynamics extra (pin >= 3.4)")
BACKENDS = [pytest.param("pinocchio", marks=needs_pinocchio), "pybullet"]

FD_STEP_RAD = 1e-4
_TILTED_XYZW = np.array([0.2, -0.3, 0.1, 0.9]) / np.linalg.norm([0.2, -0.3, 0.1, 0.9])
"""A box turned about an oblique axis (coal's box frame must follow the quaternion)."""


def _obstacles() -> list[Obstacle]:
    return [PointObstacle(np.array([-0.4, 0.0, 0.5])),
            SphereObstacle(np.array([-0.3, 0.2, 0.4]), radius_m=0.05),
            BoxObstacle(np.array([-0.2, -0.3, 0.6]), half_extents_m=np.array([0.03, 0.05, 0.04]),
                        quat_xyzw=_TILTED_XYZW)]


def _sim(obstacles: list[Obstacle], backend: str) -> ArmSimulation:
    sim = ArmSimulation(obstacles, mode="kinematic")
    sim.capsule_backend = backend
    return sim


def _pair_distances(sim: ArmSimulation) -> dict[tuple[int, int], float]:
    links, obs, d, _, _ = sim.capsule_proximity_arrays(5.0)
    return {(int(j), int(k)): float(v) for j, k, v in zip(links, obs, d)}


@pytest.mark.parametrize("backend", BACKENDS)
def test_capsule_distance_is_never_more_than_the_mesh_distance(backend: str) -> None:
    """At 200 random configurations, every link-obstacle pair (point, sphere, yawed box): the
    capsule model's distance <= PyBullet's mesh distance, and every pair is reported."""
    obstacles = _obstacles()
    rng = np.random.default_rng(11)
    worst = -np.inf
    with _sim(obstacles, backend) as sim:
        for _ in range(200):
            sim.reset(rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD))
            mesh_links, mesh_obs, mesh_d, _, _ = sim.arm_proximity_arrays(5.0)
            model = _pair_distances(sim)
            assert set(model) == {(j, k) for j in range(iiwa.NUM_JOINTS) for k in range(len(obstacles))}
            for (j, k), d in model.items():
                mesh = mesh_d[(mesh_links == j) & (mesh_obs == k)].min()
                worst = max(worst, d - mesh)
    assert worst <= 0.0, f"capsule model {worst * 1e3:.2f} mm farther than the mesh"


@needs_pinocchio
def test_pinocchio_and_pybullet_answer_for_the_same_capsules() -> None:
    """Both backends hold the same capsules: distances within 1 mm (PyBullet's GJK stops a little
    outside), and coal's points lie on the capsule and the obstacle, |p_link - p_obstacle| = d
    for every separated pair."""
    obstacles = _obstacles()
    rng = np.random.default_rng(4)
    with _sim(obstacles, "pinocchio") as fast, _sim(obstacles, "pybullet") as reference:
        for _ in range(50):
            q = rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD)
            fast.reset(q)
            reference.reset(q)
            a, b = _pair_distances(fast), _pair_distances(reference)
            assert a.keys() == b.keys()
            for pair, d in a.items():
                assert d == pytest.approx(b[pair], abs=1e-3)
                assert d <= b[pair] + 1e-6
            offsets = fast.contact_distances_m
            for _link, k, d, *points in fast.capsule_proximity_rows(5.0):
                gap = np.linalg.norm(np.subtract(points[:3], points[3:]))
                if d - offsets[int(k)] > 1e-4:
                    assert gap == pytest.approx(d - offsets[int(k)], abs=1e-6)
                    assert obstacles[int(k)].surface_distance_m(np.array(points[3:])) == pytest.approx(
                        offsets[int(k)], abs=1e-6)   # a point: on its PyBullet ball


@needs_pinocchio
def test_rows_from_pinocchio_pairs_are_the_capsule_distance_gradient() -> None:
    """LinkClearance's rows built from the Pinocchio pairs (the rows path) are -d'(q) of the same
    model's distance: central finite differences, one joint at a time."""
    obstacle = SphereObstacle(np.array([-0.2, -0.1, 0.6]), radius_m=0.05)
    clearance = LinkClearance(0.1, 0.1, 1.0, 0.5)              # every pair within 1.1 m
    rng = np.random.default_rng(3)
    with _sim([obstacle], "pinocchio") as sim:
        for _ in range(3):
            q = iiwa.HOME_Q_RAD + rng.uniform(-0.4, 0.4, iiwa.NUM_JOINTS)
            sim.reset(q)
            x = sim.ee_position_world()
            pairs = sim.capsule_proximity_rows(5.0)
            inp = ControlInput(q, sim.ee_jacobian_world(), np.zeros(3), sim.timestep_s, proximity_rows=pairs,
                               obstacle_velocities=[np.zeros(3)], ee_angular_jacobian=sim.ee_angular_jacobian_world(),
                               ee_position_world=x)
            rows = RowBuffer(iiwa.NUM_JOINTS)
            clearance.add_rows(inp, rows)
            g_rows, _ = rows.rows()
            kept = [(int(p[0]), p[2]) for p in pairs if p[2] < 1.1]
            assert len(kept) == g_rows.shape[0] >= 5
            for row, (link, d) in zip(g_rows, kept):
                if d < 0.03:
                    continue
                grad = np.zeros(iiwa.NUM_JOINTS)
                for j in range(iiwa.NUM_JOINTS):
                    step = np.eye(iiwa.NUM_JOINTS)[j] * FD_STEP_RAD
                    sim.reset(q + step)
                    ahead = _pair_distances(sim)[(link, 0)]
                    sim.reset(q - step)
                    behind = _pair_distances(sim)[(link, 0)]
                    grad[j] = (ahead - behind) / (2 * FD_STEP_RAD)
                np.testing.assert_allclose(-row, grad, atol=1e-5)


@needs_pinocchio
def test_pinocchio_capsules_follow_moving_obstacles() -> None:
    """A tilted box and a sphere moved by the simulation: every step the Pinocchio distances
    equal the PyBullet capsule client's (whose bodies the simulation moves) to its tolerance."""
    def moving() -> list[Obstacle]:
        return [BoxObstacle(np.array([-0.3, -0.3, 0.6]), half_extents_m=np.array([0.03, 0.08, 0.04]),
                            quat_xyzw=_TILTED_XYZW, velocity_world=np.array([0.1, 0.15, -0.1])),
                SphereObstacle(np.array([-0.3, 0.2, 0.4]), radius_m=0.05, velocity_world=np.array([0.2, -0.1, 0.1]))]
    with _sim(moving(), "pinocchio") as fast, _sim(moving(), "pybullet") as reference:
        q = iiwa.HOME_Q_RAD + 0.2
        first = None
        for step in range(240):
            fast.reset(q)
            reference.reset(q)
            fast.step(np.zeros(iiwa.NUM_JOINTS))
            reference.step(np.zeros(iiwa.NUM_JOINTS))
            if step % 20:
                continue
            a, b = _pair_distances(fast), _pair_distances(reference)
            first = first or a
            for pair, d in a.items():
                assert d == pytest.approx(b[pair], abs=1e-3) and d <= b[pair] + 1e-6
        assert first is not None and max(abs(a[p] - first[p]) for p in a) > 0.05     # they did move


@needs_pinocchio
def test_rows_and_arrays_give_the_same_constraint_rows() -> None:
    """The same pairs as rows of floats or as arrays: identical rows."""
    obstacles = _obstacles()
    clearance = LinkClearance(0.1, 0.05, 0.3, 0.5)
    rng = np.random.default_rng(8)
    with _sim(obstacles, "pinocchio") as sim:
        for _ in range(5):
            q = iiwa.HOME_Q_RAD + rng.uniform(-0.5, 0.5, iiwa.NUM_JOINTS)
            sim.reset(q)
            x = sim.ee_position_world()
            common = {"obstacle_velocities": [rng.normal(size=3) for _ in obstacles],
                      "ee_angular_jacobian": sim.ee_angular_jacobian_world(), "ee_position_world": x}
            pairs = sim.capsule_proximity_rows(0.4)
            by_rows = ControlInput(q, sim.ee_jacobian_world(), np.zeros(3), sim.timestep_s,
                                   proximity_rows=pairs, **common)
            by_arrays = ControlInput(q, sim.ee_jacobian_world(), np.zeros(3), sim.timestep_s,
                                     proximity_batch=pair_table_arrays(pairs), **common)
            a, b = RowBuffer(iiwa.NUM_JOINTS), RowBuffer(iiwa.NUM_JOINTS)
            clearance.add_rows(by_rows, a)
            clearance.add_rows(by_arrays, b)
            np.testing.assert_array_equal(a.rows()[0], b.rows()[0])
            np.testing.assert_array_equal(a.rows()[1], b.rows()[1])


def test_joint_box_is_the_intersection_of_the_speed_and_position_bounds() -> None:
    """At random configurations, inside and beyond the limits (and exactly at the dampers'
    margins): JointBox's one pass, on arrays and on floats, gives exactly the generic
    intersection of JointSpeedLimit's and JointPositionLimit's bounds, signs of zero included."""
    speed, position = JointSpeedLimit(), JointPositionLimit()
    box = JointBox(speed, position)
    rng = np.random.default_rng(1)
    n = iiwa.NUM_JOINTS
    at_margins = [position.limits_rad[0].copy(), position.limits_rad[1].copy()]
    for timestep_s in (1.0 / 240.0, 0.5):
        for q in [*at_margins, *(rng.uniform(iiwa.JOINT_LOWER_RAD - 0.2, iiwa.JOINT_UPPER_RAD + 0.2)
                                 for _ in range(200))]:
            inp = ControlInput(q, np.zeros((3, n)), np.zeros(3), timestep_s)
            lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
            for constraint in (speed, position):
                constraint.intersect_bounds(inp, lower, upper)
            fast_lower, fast_upper = np.empty(n), np.empty(n)
            box.fill(q, timestep_s, fast_lower, fast_upper)
            np.testing.assert_array_equal(fast_lower, lower)
            np.testing.assert_array_equal(fast_upper, upper)
            bounds = np.empty((2, n))
            box.fill_bounds(q, timestep_s, bounds)
            assert bounds.tobytes() == np.vstack([fast_lower, fast_upper]).tobytes()


def test_qp_bounds_follow_its_bound_constraints() -> None:
    """The QP's one-pass bounds are used only while its bound constraints are the default pair,
    and read the damper's gain as it is now; other constraints take the general path."""
    from dataclasses import replace

    from armbug.control.qp import QpController

    n = iiwa.NUM_JOINTS
    inp = ControlInput(iiwa.HOME_Q_RAD.copy(), np.zeros((3, n)), np.zeros(3), 1.0 / 240.0)
    controller = QpController()
    position = controller.bound_constraints[1]
    assert isinstance(position, JointPositionLimit)
    position.gain_1_s = 0.5
    controller._fill_bounds(inp)
    expected_lower, expected_upper = position.velocity_bounds(inp.q_rad, inp.timestep_s)
    speed_rad_s = iiwa.JOINT_SPEED_LIMIT_RAD_S * JointSpeedLimit().safety
    np.testing.assert_array_equal(controller._workspace.ub_qd, np.minimum(expected_upper, speed_rad_s))
    np.testing.assert_array_equal(controller._workspace.lb_qd, np.maximum(expected_lower, -speed_rad_s))
    slow = replace(iiwa.IIWA14, joint_speed_limit_rad_s=iiwa.JOINT_SPEED_LIMIT_RAD_S / 4)
    controller.bound_constraints = [JointSpeedLimit(slow)]                 # no position damper
    controller._fill_bounds(inp)
    np.testing.assert_array_equal(controller._workspace.ub_qd, slow.joint_speed_limit_rad_s * JointSpeedLimit().safety)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_qp_parameter_picks_the_capsule_backend(backend: str) -> None:
    """`qp.capsule_backend` reaches the simulation; result.json records who answered; a bad
    name is an InputError naming the parameter."""
    from armbug import InputError, run_trial, seed_scenario
    from armbug.control import make_controller

    result = run_trial(seed_scenario(0), controller="qp", controller_params={"capsule_backend": backend},
                       max_time=0.5)
    assert result.metrics["capsule_backend"] == backend and result.metrics["link_model"] == "capsules"
    with pytest.raises(InputError, match="qp.capsule_backend"):
        make_controller("qp", {"capsule_backend": "fcl"})
