"""armbug.geometry: shortest path round a ball, segment distance, random rotations."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from armbug.core.geometry import (
    quat_xyzw_to_matrix,
    random_rotation,
    segment_ball_distance_m,
    shortest_path_around_ball_m,
)

GEOM_SETTINGS = settings(max_examples=80, deadline=None)

coord = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(coord, coord, coord).map(np.array)
radius = st.floats(0.05, 1.0)
quat = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(v * v for v in q) > 0.1).map(
    lambda q: np.array(q) / np.linalg.norm(q))


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# -- hand-computed cases ------------------------------------------------------------------------

def test_segment_missing_the_ball_gives_the_straight_distance():
    a = np.array([0.0, 0.0, 0.0])
    b = np.array([3.0, 4.0, 0.0])
    center = np.array([0.0, 5.0, 0.0])
    # The centre projects onto the segment at 4/5 of its length, (2.4, 3.2), at distance 3.
    assert segment_ball_distance_m(a, b, center) == pytest.approx(3.0, rel=1e-12)
    assert shortest_path_around_ball_m(a, b, center, 2.9) == pytest.approx(5.0, abs=1e-12)
    assert shortest_path_around_ball_m(a, b, center, 3.1) > 5.0


def test_head_on_symmetric_case_a2_r1():
    # A = (-2,0,0), B = (2,0,0), C = 0, r = 1: two tangents of length sqrt(4 - 1) = sqrt(3) each,
    # each touching at 60 deg from its own axis (cos = r/a = 1/2), so the arc spans 180 - 2*60 = 60 deg.
    expected = 2.0 * math.sqrt(3.0) + math.pi / 3.0
    got = shortest_path_around_ball_m(np.array([-2.0, 0, 0]), np.array([2.0, 0, 0]), np.zeros(3), 1.0)
    assert got == pytest.approx(expected, rel=1e-12)


def test_two_points_at_r_sqrt2_120_degrees_apart():
    # |A| = |B| = r*sqrt(2), angle ACB = 120 deg. From A the tangent touches where OTA is a right
    # isosceles triangle: tangent point at 45 deg from A's direction, tangent length r. Build the
    # tangent points explicitly and add up the pieces.
    r = 0.7
    a = r * math.sqrt(2.0) * np.array([1.0, 0.0, 0.0])
    b = _rot_z(math.radians(120.0)) @ a
    t_a = r * np.array([math.cos(math.radians(45.0)), math.sin(math.radians(45.0)), 0.0])
    t_b = r * np.array([math.cos(math.radians(75.0)), math.sin(math.radians(75.0)), 0.0])
    assert np.dot(t_a, a - t_a) == pytest.approx(0.0, abs=1e-12)   # really tangent
    assert np.dot(t_b, b - t_b) == pytest.approx(0.0, abs=1e-12)
    expected = np.linalg.norm(a - t_a) + r * math.radians(30.0) + np.linalg.norm(b - t_b)
    assert expected == pytest.approx(2 * r + math.pi * r / 6, rel=1e-12)
    assert shortest_path_around_ball_m(a, b, np.zeros(3), r) == pytest.approx(expected, rel=1e-12)


def test_two_points_at_r_sqrt2_right_angle_segment_just_touches():
    # The chord's midpoint is at distance r*sqrt(2)*cos(45 deg) = r: the segment grazes the ball,
    # so the answer is the chord length 2r whichever branch the implementation takes.
    r = 0.3
    a = np.array([r * math.sqrt(2.0), 0.0, 0.0])
    b = np.array([0.0, r * math.sqrt(2.0), 0.0])
    assert shortest_path_around_ball_m(a, b, np.zeros(3), r) == pytest.approx(2 * r, rel=1e-9)


# -- an independent construction: circumscribed polygon visibility graph (2-D) ---------------------

def _polygon_shortest_2d(a: np.ndarray, b: np.ndarray, r: float, n: int = 1440) -> float:
    """Shortest path from a to b outside the open disc (0, r), on the visibility graph of a
    regular n-gon circumscribing the disc: an upper bound converging as O(1/n^2)."""
    def clear(p: np.ndarray, qs: np.ndarray) -> np.ndarray:
        d = qs - p                                                         # (m, 2)
        dd = np.einsum("ij,ij->i", d, d)
        s = np.clip(-(d @ p) / np.where(dd > 0.0, dd, 1.0), 0.0, 1.0)
        closest = p + s[:, None] * d
        return np.linalg.norm(closest, axis=1) >= r * (1.0 - 1e-12)

    if clear(a, b[None])[0]:
        return float(np.linalg.norm(a - b))
    ang = 2.0 * math.pi * np.arange(n) / n
    vertices = (r / math.cos(math.pi / n)) * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    edge = 2.0 * r * math.tan(math.pi / n)
    ia = np.flatnonzero(clear(a, vertices))
    ib = np.flatnonzero(clear(b, vertices))
    steps = np.abs(ia[:, None] - ib[None, :]) % n
    around = edge * np.minimum(steps, n - steps)
    total = (np.linalg.norm(vertices[ia] - a, axis=1)[:, None] + around
             + np.linalg.norm(vertices[ib] - b, axis=1)[None, :])
    return float(total.min())


@GEOM_SETTINGS
@given(ang_a=st.floats(0.0, 2 * math.pi), ang_b=st.floats(0.0, 2 * math.pi),
       ka=st.floats(1.02, 4.0), kb=st.floats(1.02, 4.0), r=radius, q=quat, t=vec3)
def test_matches_polygon_visibility_graph(ang_a, ang_b, ka, kb, r, q, t):
    a2 = ka * r * np.array([math.cos(ang_a), math.sin(ang_a)])
    b2 = kb * r * np.array([math.cos(ang_b), math.sin(ang_b)])
    reference = _polygon_shortest_2d(a2, b2, r)
    # Embed the plane in 3-D with an arbitrary rotation and translation.
    rot = quat_xyzw_to_matrix(q)
    a3 = rot @ np.array([*a2, 0.0]) + t
    b3 = rot @ np.array([*b2, 0.0]) + t
    got = shortest_path_around_ball_m(a3, b3, t, r)
    # The polygon path is feasible, so never shorter than the true shortest path, and within
    # O((pi/n)^2) of it.
    assert got <= reference + 1e-9
    assert got >= reference - 2e-5 * (reference + r)


# -- properties ---------------------------------------------------------------------------------

@GEOM_SETTINGS
@given(a=vec3, b=vec3, c=vec3, r=radius)
def test_bounds_and_symmetry(a, b, c, r):
    assume(np.linalg.norm(a - c) > 1.01 * r and np.linalg.norm(b - c) > 1.01 * r)
    straight = float(np.linalg.norm(b - a))
    got = shortest_path_around_ball_m(a, b, c, r)
    assert straight - 1e-12 <= got <= straight + math.pi * r + 1e-12
    assert shortest_path_around_ball_m(b, a, c, r) == pytest.approx(got, rel=1e-12, abs=1e-12)


@GEOM_SETTINGS
@given(a=vec3, b=vec3, c=vec3, r=radius, q=quat, t=vec3)
def test_invariant_under_rigid_motion(a, b, c, r, q, t):
    assume(np.linalg.norm(a - c) > 1.01 * r and np.linalg.norm(b - c) > 1.01 * r)
    rot = quat_xyzw_to_matrix(q)
    got = shortest_path_around_ball_m(a, b, c, r)
    moved = shortest_path_around_ball_m(rot @ a + t, rot @ b + t, rot @ c + t, r)
    assert moved == pytest.approx(got, rel=1e-9, abs=1e-9)


@GEOM_SETTINGS
@given(a=vec3, b=vec3, c=vec3)
def test_segment_ball_distance_matches_sampling(a, b, c):
    n = 20001
    s = np.linspace(0.0, 1.0, n)[:, None]
    sampled = float(np.min(np.linalg.norm(a + s * (b - a) - c, axis=1)))
    got = segment_ball_distance_m(a, b, c)
    spacing = float(np.linalg.norm(b - a)) / (n - 1)
    assert got <= sampled + 1e-12
    assert got >= sampled - spacing - 1e-12


def test_segment_ball_distance_degenerate_segment():
    a = np.array([1.0, 2.0, 3.0])
    assert segment_ball_distance_m(a, a.copy(), np.array([1.0, 2.0, 5.0])) == pytest.approx(2.0)


# -- rotations ----------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 7, 12345])
def test_random_rotation_is_proper_orthonormal_and_deterministic(seed):
    rot = random_rotation(np.random.default_rng(seed))
    assert rot.shape == (3, 3)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    assert np.array_equal(rot, random_rotation(np.random.default_rng(seed)))


def test_random_rotation_differs_between_seeds_and_is_unbiased():
    rots = np.array([random_rotation(np.random.default_rng(s)) for s in range(2000)])
    assert not np.array_equal(rots[0], rots[1])
    # Haar measure on SO(3): E[R] = 0; each entry has variance 1/3, so the mean of 2000 draws has
    # std ~0.013.
    assert np.max(np.abs(rots.mean(axis=0))) < 0.06


@GEOM_SETTINGS
@given(q=quat)
def test_quaternion_matrix_matches_pybullet(q):
    expected = np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
    np.testing.assert_allclose(quat_xyzw_to_matrix(q), expected, atol=1e-12)
