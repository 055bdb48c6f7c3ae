"""The boundary-following explainer: the geometry it integrates, and the animation file."""

from __future__ import annotations

import numpy as np
import pytest

from armbug.core.errors import InputError
from armbug.viz.explainer import explainer_paths, rotation_axis, tangent_from_rotation


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_fixed_plane_gives_a_great_circle_and_recomputing_a_spiral(seed):
    paths = explainer_paths(seed, samples=60)
    gc, sp = paths.great_circle, paths.spiral
    np.testing.assert_allclose(np.linalg.norm(gc, axis=1), 1.0, atol=1e-12)     # on the sphere
    np.testing.assert_allclose(np.linalg.norm(sp, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(gc @ paths.plane_normal, 0.0, atol=1e-12)        # in the entry plane
    np.testing.assert_allclose(gc[0], sp[0])                                     # same entry point ...
    t0 = tangent_from_rotation(gc[0], paths.rotation)
    step = sp[1] - sp[0]
    assert float(step @ t0) / np.linalg.norm(step) > 0.99                        # ... and first direction
    assert np.max(np.abs(sp @ paths.plane_normal)) > 0.2                         # the spiral leaves the plane
    axis = rotation_axis(paths.rotation)
    np.testing.assert_allclose(paths.rotation @ axis, axis, atol=1e-9)
    latitude = sp @ axis            # n x R n = sin(phi) (a - (a.n) n) + (1 - cos(phi)) (a.n) (n x a)
    assert np.all(np.diff(latitude) > -1e-9) and latitude[-1] > latitude[0] + 0.5   # it winds towards R's axis
    if seed == 0:                                                                # the explainer's default
        assert latitude[-1] > 0.99


def test_rotation_axis_of_a_known_rotation():
    angle = 0.7
    rz = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(rotation_axis(rz), [0.0, 0.0, 1.0], atol=1e-12)
    flip = np.diag([-1.0, -1.0, 1.0])                                            # angle pi
    np.testing.assert_allclose(np.abs(rotation_axis(flip)), [0.0, 0.0, 1.0], atol=1e-12)


def test_explainer_needs_two_frames():
    with pytest.raises(InputError):
        explainer_paths(0, samples=1)


def test_explainer_gif_and_mp4_decode(tmp_path):
    pytest.importorskip("matplotlib")
    iio = pytest.importorskip("imageio.v3")
    pytest.importorskip("imageio_ffmpeg")
    from armbug.viz.explainer import make_explainer

    gif = make_explainer(tmp_path / "e.gif", seed=0, frames=4, width_px=240, height_px=200)
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == 4 and frames.shape[1:3] == (200, 240)
    assert not np.array_equal(frames[0], frames[-1])                             # it moves
    assert len(np.unique(frames[-1][..., :3].reshape(-1, 3), axis=0)) > 20
    mp4 = make_explainer(tmp_path / "e.mp4", seed=0, frames=3, width_px=240, height_px=200)
    decoded = [np.asarray(f) for f in iio.imiter(mp4, plugin="FFMPEG")]
    assert len(decoded) == 3 and decoded[0].shape == (200, 240, 3)
