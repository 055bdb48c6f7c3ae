"""Pinocchio's M, C, g on the iiwa URDF against PyBullet's own dynamics (random states)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from armbug.core import iiwa  # noqa: E402
from armbug.robots._pybullet import pb  # noqa: E402
from armbug.robots.dynamics import GRAVITY_M_S2, ArmDynamics, urdf_file_path  # noqa: E402

REL_TOL = 1e-6


@pytest.fixture(scope="module")
def pybullet_arm():
    """A DIRECT client with gravity and the iiwa loaded with the URDF's own inertias."""
    cid = pb.connect(pb.DIRECT)
    pb.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=cid)
    body = pb.loadURDF(urdf_file_path(), [0.0, 0.0, 0.0], useFixedBase=True,
                       flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    yield cid, body
    pb.disconnect(physicsClientId=cid)


@pytest.fixture(scope="module")
def dynamics() -> ArmDynamics:
    return ArmDynamics()


def _random_states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.uniform(iiwa.JOINT_LOWER_RAD, iiwa.JOINT_UPPER_RAD)
        yield q, rng.uniform(-2.0, 2.0, iiwa.NUM_JOINTS), rng.uniform(-5.0, 5.0, iiwa.NUM_JOINTS)


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_mass_matrix_matches_pybullet(pybullet_arm, dynamics: ArmDynamics) -> None:
    cid, body = pybullet_arm
    for q, _, _ in _random_states(20, 1):
        expected = np.array(pb.calculateMassMatrix(body, q.tolist(), physicsClientId=cid))
        got = dynamics.mass_matrix(q)
        assert _rel_err(got, expected) <= REL_TOL
        np.testing.assert_array_equal(got, got.T)
        assert np.all(np.linalg.eigvalsh(got) > 0.0)


def test_inverse_dynamics_and_its_parts_match_pybullet(pybullet_arm, dynamics: ArmDynamics) -> None:
    cid, body = pybullet_arm
    zeros = [0.0] * iiwa.NUM_JOINTS
    for q, qd, qdd in _random_states(20, 2):
        expected = np.array(pb.calculateInverseDynamics(body, q.tolist(), qd.tolist(), qdd.tolist(),
                                                        physicsClientId=cid))
        assert _rel_err(dynamics.inverse_dynamics(q, qd, qdd), expected) <= REL_TOL
        gravity = np.array(pb.calculateInverseDynamics(body, q.tolist(), zeros, zeros, physicsClientId=cid))
        assert _rel_err(dynamics.gravity_torque(q), gravity) <= REL_TOL
        # M qdd + C qd + g, assembled from the parts, is the whole.
        whole = dynamics.mass_matrix(q) @ qdd + dynamics.coriolis_torque(q, qd) + dynamics.gravity_torque(q)
        assert _rel_err(whole, expected) <= REL_TOL


def test_coriolis_is_quadratic_in_velocity(dynamics: ArmDynamics) -> None:
    for q, qd, _ in _random_states(5, 3):
        np.testing.assert_allclose(dynamics.coriolis_torque(q, 2.0 * qd), 4.0 * dynamics.coriolis_torque(q, qd),
                                   rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(dynamics.coriolis_torque(q, np.zeros(iiwa.NUM_JOINTS)), 0.0, atol=1e-12)


def test_urdf_damping_is_read(dynamics: ArmDynamics) -> None:
    np.testing.assert_array_equal(dynamics.joint_damping_n_m_s, np.full(iiwa.NUM_JOINTS, 0.5))
    np.testing.assert_allclose(dynamics.damping_torque(np.ones(iiwa.NUM_JOINTS)), -0.5)


def test_forward_dynamics_inverts_inverse_dynamics(dynamics: ArmDynamics) -> None:
    for q, qd, qdd in _random_states(10, 4):
        tau = dynamics.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(dynamics.forward_dynamics(q, qd, tau), qdd, rtol=1e-8, atol=1e-8)


def test_ee_position_matches_pybullet(kin_sim, dynamics: ArmDynamics) -> None:
    for q, _, _ in _random_states(10, 5):
        kin_sim.reset(q)
        np.testing.assert_allclose(dynamics.ee_position_world(q), kin_sim.ee_position_world(), atol=1e-6)
