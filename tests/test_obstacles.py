"""armbug.obstacles: signed distance, outward normal, closest point and segment clearance."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from armbug.core.obstacles import BoxObstacle, PointObstacle, SphereObstacle

SETTINGS = settings(max_examples=60, deadline=None)
FD_STEP_M = 1e-6

CENTER = np.array([-0.4, 0.05, 0.5])
TILT_XYZW = np.array([0.2, -0.3, 0.5, 0.7]) / np.linalg.norm([0.2, -0.3, 0.5, 0.7])


def _shapes():
    return {
        "point": PointObstacle(CENTER.copy()),
        "sphere": SphereObstacle(CENTER.copy(), radius_m=0.08),
        "box": BoxObstacle(CENTER.copy(), half_extents_m=np.array([0.1, 0.05, 0.2])),
        "rotated-box": BoxObstacle(CENTER.copy(), half_extents_m=np.array([0.1, 0.05, 0.2]),
                                   quat_xyzw=TILT_XYZW.copy()),
    }


SHAPES = _shapes()
shape_name = st.sampled_from(sorted(SHAPES))
offset = st.tuples(*[st.floats(-0.5, 0.5)] * 3).map(np.array)


def _fd_gradient(obstacle, x: np.ndarray) -> np.ndarray:
    grad = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = FD_STEP_M
        grad[i] = (obstacle.surface_distance_m(x + e) - obstacle.surface_distance_m(x - e)) / (2 * FD_STEP_M)
    return grad


@SETTINGS
@given(name=shape_name, off=offset)
def test_normal_is_unit_and_the_distance_gradient_outside(name, off):
    obstacle = SHAPES[name]
    x = CENTER + off
    d, n = obstacle.distance_and_normal(x)
    assume(d > 0.01)   # outside, clear of the surface by more than the FD step
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
    # The distance to a convex set is C^1 outside it, with gradient = the outward normal. Where it
    # is not C^2 (x level with a box face, edge or corner) the central difference errs by up to
    # step / (4 d) <= 2.5e-5.
    np.testing.assert_allclose(_fd_gradient(obstacle, x), n, atol=5e-5)
    assert obstacle.surface_distance_m(x) == d


@SETTINGS
@given(name=shape_name, off=offset)
def test_closest_point_lies_on_the_surface(name, off):
    obstacle = SHAPES[name]
    x = CENTER + off
    d, n = obstacle.distance_and_normal(x)
    assume(abs(d) > 1e-6)
    p = obstacle.closest_point_world(x)
    assert abs(obstacle.surface_distance_m(p)) < 1e-9
    assert np.linalg.norm(x - p) == pytest.approx(abs(d), abs=1e-9)
    # x - p points along the outward normal outside, against it inside.
    np.testing.assert_allclose(x - p, d * n, atol=1e-9)


@SETTINGS
@given(name=shape_name, off=offset)
def test_closest_point_is_no_farther_than_sampled_surface_points(name, off):
    """No surface point found by sampling is nearer to an outside x than the reported distance."""
    obstacle = SHAPES[name]
    x = CENTER + off
    d = obstacle.surface_distance_m(x)
    assume(d > 1e-3)
    rng = np.random.default_rng(0)
    probes = CENTER + rng.uniform(-0.6, 0.6, (400, 3))
    surface = np.array([obstacle.closest_point_world(p) for p in probes])
    assert np.min(np.linalg.norm(surface - x, axis=1)) >= d - 1e-9


@SETTINGS
@given(name=shape_name, a_off=offset, b_off=offset)
def test_segment_clearance_against_sampling(name, a_off, b_off):
    obstacle = SHAPES[name]
    a, b = CENTER + a_off, CENTER + b_off
    n = 1001
    s = np.linspace(0.0, 1.0, n)
    sampled = min(obstacle.surface_distance_m(a + si * (b - a)) for si in s)
    got = obstacle.segment_clearance_m(a, b)
    length = float(np.linalg.norm(b - a))
    # The true minimum lies within half a sample spacing (distance is 1-Lipschitz) below `sampled`;
    # a sampled implementation (64 samples for boxes) may overestimate it by half its own spacing.
    assert got >= sampled - length / (n - 1) - 1e-12
    assert got <= min(obstacle.surface_distance_m(a), obstacle.surface_distance_m(b)) + 1e-12
    own_spacing = 0.0 if name in ("point", "sphere") else length / 63
    assert got <= sampled + own_spacing / 2 + 1e-12


def test_point_and_sphere_distances_are_radial():
    x = CENTER + np.array([0.3, -0.4, 0.0])          # 0.5 from the centre
    assert SHAPES["point"].surface_distance_m(x) == pytest.approx(0.5)
    assert SHAPES["sphere"].surface_distance_m(x) == pytest.approx(0.5 - 0.08)
    np.testing.assert_allclose(SHAPES["sphere"].distance_and_normal(x)[1], [0.6, -0.8, 0.0])
    np.testing.assert_allclose(SHAPES["point"].closest_point_world(x), CENTER)


def test_box_inside_point_gives_negative_distance_to_the_nearest_face():
    box = SHAPES["box"]                                # half extents (0.1, 0.05, 0.2), axis-aligned
    x = CENTER + np.array([0.02, -0.03, 0.15])          # room to faces: 0.08, 0.02 (-y), 0.05
    d, n = box.distance_and_normal(x)
    assert d == pytest.approx(-0.02)
    np.testing.assert_allclose(n, [0.0, -1.0, 0.0])
    np.testing.assert_allclose(box.closest_point_world(x), CENTER + np.array([0.02, -0.05, 0.15]))
    # Rotated: the same point in the box frame.
    rbox = SHAPES["rotated-box"]
    rot = np.array(pb.getMatrixFromQuaternion(TILT_XYZW.tolist())).reshape(3, 3)
    xr = CENTER + rot @ np.array([0.02, -0.03, 0.15])
    dr, nr = rbox.distance_and_normal(xr)
    assert dr == pytest.approx(-0.02)
    np.testing.assert_allclose(nr, rot @ np.array([0.0, -1.0, 0.0]), atol=1e-12)


def test_box_distance_along_a_rotated_axis():
    rbox = SHAPES["rotated-box"]
    rot = np.array(pb.getMatrixFromQuaternion(TILT_XYZW.tolist())).reshape(3, 3)
    # 0.3 beyond the +z face, and diagonally beyond a corner.
    x_face = CENTER + rot @ np.array([0.0, 0.0, 0.5])
    assert rbox.surface_distance_m(x_face) == pytest.approx(0.3)
    x_corner = CENTER + rot @ np.array([0.13, 0.09, 0.2 + 0.12])
    assert rbox.surface_distance_m(x_corner) == pytest.approx(math.sqrt(0.03**2 + 0.04**2 + 0.12**2))


def test_box_distance_agrees_with_pybullet_closest_points():
    """An independent check: Bullet's GJK distance between the box and a tiny sphere."""
    rbox = SHAPES["rotated-box"]
    cid = pb.connect(pb.DIRECT)
    try:
        box_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=rbox.half_extents_m.tolist(),
                                            physicsClientId=cid)
        box_body = pb.createMultiBody(0.0, box_shape, basePosition=CENTER.tolist(),
                                      baseOrientation=TILT_XYZW.tolist(), physicsClientId=cid)
        probe_radius = 0.001
        probe_shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=probe_radius, physicsClientId=cid)
        probe = pb.createMultiBody(0.0, probe_shape, basePosition=[5.0, 5.0, 5.0], physicsClientId=cid)
        rng = np.random.default_rng(3)
        checked = 0
        for _ in range(30):
            x = CENTER + rng.uniform(-0.4, 0.4, 3)
            d = rbox.surface_distance_m(x)
            if d < 0.01:
                continue
            pb.resetBasePositionAndOrientation(probe, x.tolist(), [0, 0, 0, 1], physicsClientId=cid)
            (contact, *_) = pb.getClosestPoints(box_body, probe, 5.0, physicsClientId=cid)
            assert contact[8] + probe_radius == pytest.approx(d, abs=1e-3)
            checked += 1
        assert checked >= 10
    finally:
        pb.disconnect(physicsClientId=cid)


def test_moving_obstacle_advances_and_clone_is_independent():
    o = PointObstacle(CENTER.copy(), velocity_world=np.array([0.1, 0.0, -0.2]))
    twin = o.clone()
    assert o.advance(0.5)
    np.testing.assert_allclose(o.center_world, CENTER + [0.05, 0.0, -0.1])
    np.testing.assert_array_equal(twin.center_world, CENTER)
    assert not PointObstacle(CENTER.copy()).advance(0.5)
