"""The float paths (core.floatvec, Obstacle.distance_and_normal_floats, segment_clearance_floats)
against the numpy ones on random inputs: points and spheres bit for bit (the same operations in
the same order), boxes and sums of products to 1e-12."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from armbug.core import floatvec as fv
from armbug.core.geometry import segment_ball_distance_m
from armbug.core.obstacles import BoxObstacle, Obstacle, PointObstacle, SphereObstacle

SETTINGS = settings(max_examples=200, deadline=None)
TOL = 1e-12
TILT_XYZW = np.array([0.2, -0.3, 0.5, 0.7]) / np.linalg.norm([0.2, -0.3, 0.5, 0.7])

coord = st.floats(-1.0, 1.0)
vec3 = st.tuples(coord, coord, coord)
vec2 = st.tuples(coord, coord)


def _shapes_3d(center: tuple[float, ...]) -> list[Obstacle]:
    c = np.array(center)
    return [PointObstacle(c.copy()), SphereObstacle(c.copy(), radius_m=0.08),
            BoxObstacle(c.copy(), half_extents_m=np.array([0.1, 0.05, 0.2])),
            BoxObstacle(c.copy(), half_extents_m=np.array([0.1, 0.05, 0.2]), quat_xyzw=TILT_XYZW.copy())]


def _shapes_2d(center: tuple[float, ...], yaw_rad: float) -> list[Obstacle]:
    c = np.array(center)
    return [PointObstacle(c.copy()), SphereObstacle(c.copy(), radius_m=0.3),
            BoxObstacle(c.copy(), half_extents_m=np.array([0.4, 0.1]), yaw_rad=yaw_rad)]


@SETTINGS
@given(st.lists(coord, min_size=1, max_size=9), st.floats(0.25, 2.0))
def test_dot_of_any_length_matches_numpy(a: list[float], shift: float) -> None:
    """The DLS lock-and-resolve takes dot products of 7-vectors (joint rows)."""
    b = [x + shift for x in reversed(a)]
    assert abs(fv.dot(a, b) - float(np.array(a) @ np.array(b))) <= TOL


def _check(obstacle: Obstacle, x: tuple[float, ...]) -> None:
    d_ref, n_ref = obstacle.distance_and_normal(np.array(x))
    d, n = obstacle.distance_and_normal_floats(x)
    assert isinstance(d, float) and isinstance(n, tuple) and len(n) == len(x)
    if isinstance(obstacle, BoxObstacle):
        assert abs(d - d_ref) <= TOL
        assert max(abs(a - b) for a, b in zip(n, n_ref.tolist())) <= TOL
    else:
        assert (d, n) == (float(d_ref), tuple(n_ref.tolist()))


@SETTINGS
@given(vec3, vec3)
def test_distance_and_normal_floats_match_numpy_3d(center: tuple[float, ...], x: tuple[float, ...]) -> None:
    for obstacle in _shapes_3d(center):
        _check(obstacle, x)
        _check(obstacle, center)                     # the centre: the fallback normal / a face


@SETTINGS
@given(vec2, vec2, st.floats(-math.pi, math.pi))
def test_distance_and_normal_floats_match_numpy_2d(center: tuple[float, ...], x: tuple[float, ...],
                                                   yaw: float) -> None:
    for obstacle in _shapes_2d(center, yaw):
        _check(obstacle, x)
        _check(obstacle, center)
        if isinstance(obstacle, BoxObstacle):
            points = np.array([x, center, (x[0], center[1])])
            ref = [obstacle.distance_and_normal(p)[0] for p in points]
            np.testing.assert_allclose(obstacle.surface_distances_m(points), ref, rtol=0.0, atol=TOL)


@SETTINGS
@given(vec3, vec3, vec3)
def test_segment_clearance_floats_match_numpy(center: tuple[float, ...], a: tuple[float, ...],
                                              b: tuple[float, ...]) -> None:
    an, bn = np.array(a), np.array(b)
    for obstacle in _shapes_3d(center):
        if isinstance(obstacle, BoxObstacle):      # the samples, one by one (boxes batch them)
            ref = min(obstacle.distance_and_normal(an + s * (bn - an))[0] for s in np.linspace(0.0, 1.0, 64))
        else:                                      # the analytic distance from the segment
            ref = segment_ball_distance_m(an, bn, obstacle.center_world) - obstacle.curvature_radius_m
        assert abs(obstacle.segment_clearance_m(an, bn) - ref) <= TOL
        assert abs(obstacle.segment_clearance_floats(a, b) - ref) <= TOL
    point = PointObstacle(np.array(center))
    assert point.segment_clearance_floats(a, a) == point.distance_and_normal_floats(a)[0]


@SETTINGS
@given(st.one_of(vec2, vec3), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_vector_helpers_match_numpy(a: tuple[float, ...], ka: float, kb: float) -> None:
    an = np.array(a)
    bn = an[::-1].copy() + 0.25
    b = tuple(bn.tolist())
    assert fv.sub(a, b) == tuple((an - bn).tolist())
    assert fv.add(a, b) == tuple((an + bn).tolist())
    assert fv.scale(ka, a) == tuple((ka * an).tolist())
    assert fv.combine(ka, a, kb, b) == tuple((ka * an + kb * bn).tolist())
    assert fv.scale_div(b, 1.5 + ka * ka) == tuple((bn / (1.5 + ka * ka)).tolist())
    assert abs(fv.dot(a, b) - float(an @ bn)) <= TOL
    u, length = fv.unit(a)
    assert abs(length - float(np.linalg.norm(an))) <= TOL
    expected = an / length if length > fv.PARALLEL_EPS else an
    assert max(abs(p - q) for p, q in zip(u, expected.tolist())) <= TOL


@SETTINGS
@given(vec3, st.floats(-math.pi, math.pi))
def test_rotations_match_numpy(v: tuple[float, ...], yaw: float) -> None:
    for rot in (BoxObstacle(np.zeros(3), quat_xyzw=TILT_XYZW.copy())._rotation_box_to_world,
                BoxObstacle(np.zeros(2), half_extents_m=np.ones(2), yaw_rad=yaw)._rotation_box_to_world):
        vn = np.array(v[:rot.shape[0]])
        vt = tuple(vn.tolist())
        rows = rot.tolist()
        assert max(abs(p - q) for p, q in zip(fv.mat_vec(rows, vt), (rot @ vn).tolist())) <= TOL
        assert max(abs(p - q) for p, q in zip(fv.mat_t_vec(rows, vt), (rot.T @ vn).tolist())) <= TOL
