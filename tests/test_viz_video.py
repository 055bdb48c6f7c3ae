"""Headless video: camera projection, frame schedule, MP4/GIF decoding, and the composited drawing
where the projected end-effector positions are."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("PIL")
iio = pytest.importorskip("imageio.v3")
pytest.importorskip("imageio_ffmpeg")

import armbug  # noqa: E402
from armbug.core.errors import InputError  # noqa: E402
from armbug.planners import Mode  # noqa: E402
from armbug.viz.camera import (  # noqa: E402
    CAMERA_PRESETS,
    CameraSpec,
    camera_preset,
    project_world_to_pixels,
    projected_radius_px,
)
from armbug.viz.debug import TANGENT_EVERY_STEPS, TANGENT_LENGTH_M  # noqa: E402
from armbug.viz.overlay import (  # noqa: E402
    EE_RING_RADIUS_PX,
    REFERENCE_HEIGHT_PX,
    SWITCH_RING_RADIUS_PX,
    TARGET_RADIUS_PX,
    OverlayStyle,
    TrialOverlay,
)
from armbug.viz.records import TrialRecord, frame_sample_indices, switch_indices  # noqa: E402
from armbug.viz.scene import ReplayScene  # noqa: E402
from armbug.viz.video import caption_text, ee_pixels_per_frame, frame_count, render_trial_video  # noqa: E402

WIDTH, HEIGHT, FPS = 640, 480, 10.0
RED_MIN, OTHER_MAX = 150, 100
"""A pixel is red-dominant with r > RED_MIN and g, b < OTHER_MAX."""
MIN_FRAME_STD = 10.0
"""A frame whose pixel standard deviation is below this is blank."""
MIN_DISTINCT_COLOURS = 50
KEEP_OUT_PX = 4
"""Extra margin round markers the trail check stays away from [px]."""
MIN_RED_FRACTION = 0.95


@pytest.fixture(scope="module")
def bf_result():
    """Boundary-following, seed 0, kinematic: reached in ~2.8 s with two mode switches."""
    result = armbug.run_trial(armbug.seed_scenario(0), sim="kinematic")
    assert result.status == "reached" and result.metrics["mode_switches"] == 2
    return result


@pytest.fixture(scope="module")
def mp4(bf_result, tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "bf.mp4"
    return render_trial_video(bf_result, out, fps=FPS, width=WIDTH, height=HEIGHT, gif=True, gif_fps=5.0)


def _red(px: np.ndarray) -> np.ndarray:
    px = px.astype(int)
    return (px[..., 0] > RED_MIN) & (px[..., 1] < OTHER_MAX) & (px[..., 2] < OTHER_MAX)


def _not_blank(frame: np.ndarray) -> None:
    assert frame.std() > MIN_FRAME_STD
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > MIN_DISTINCT_COLOURS
    assert frame.mean() > 30.0          # not black


# -- camera -------------------------------------------------------------------------------------------
def test_default_camera_looks_at_the_task_plane_from_minus_x():
    cam = CameraSpec()
    eye = cam.eye_world()
    assert eye[0] < -1.0 and abs(eye[1]) < 1e-9
    right, up = cam.right_up_world()
    np.testing.assert_allclose(right, [0.0, -1.0, 0.0], atol=1e-9)     # world +y to the image's left
    assert up[2] > 0.99
    u, v = project_world_to_pixels(np.array(cam.target_world), cam, WIDTH, HEIGHT)[0]
    assert u == pytest.approx(WIDTH / 2) and v == pytest.approx(HEIGHT / 2)


def test_projection_lands_on_the_rendered_robot(bf_result):
    """Project the link frames: PyBullet's segmentation mask shows the robot at those pixels."""
    cam = CameraSpec()
    w, h = 320, 240
    traj = bf_result.trajectory
    with ReplayScene(bf_result.scenario.obstacles, with_arm=True, floor=False) as scene:
        hits = total = 0
        for i in (0, len(traj) // 2, len(traj) - 1):
            scene.set_state(traj.q[i])
            frames = scene.link_frames_world()
            np.testing.assert_allclose(frames[-1], traj.x[i], atol=1e-9)   # last frame = EE point
            seg = scene.render_segmentation(cam, w, h)
            for u, v in project_world_to_pixels(frames, cam, w, h):
                total += 1
                hits += (int(seg[int(v), int(u)]) & 0xFFFFFF) == scene.robot_id
    assert hits == total


def test_camera_presets_and_bad_camera():
    assert camera_preset("side") == CameraSpec()
    assert set(CAMERA_PRESETS) >= {"side", "oblique", "top", "wide"}
    with pytest.raises(InputError, match="unknown camera preset"):
        camera_preset("nope")
    with pytest.raises(InputError, match="distance_m"):
        CameraSpec(distance_m=0.0)
    behind = CameraSpec().eye_world() - np.array([1.0, 0.0, 0.0])       # behind the camera
    assert np.all(np.isnan(project_world_to_pixels(behind, CameraSpec(), WIDTH, HEIGHT)))


# -- frame schedule -----------------------------------------------------------------------------------
@pytest.mark.parametrize("duration, fps", [(2.8416666, 30.0), (10.0, 30.0), (0.0, 30.0), (1.0 / 240, 10.0)])
def test_frame_schedule(duration, fps):
    t = np.arange(int(round(duration * 240)) + 1) / 240.0
    idx = frame_sample_indices(t, fps, hold_s=0.5)
    assert len(idx) == frame_count(t[-1], fps, hold_s=0.5) == int(round(t[-1] * fps)) + 1 + int(round(0.5 * fps))
    main = idx[: int(round(t[-1] * fps)) + 1]
    assert main[-1] == len(t) - 1 and np.all(np.diff(main) >= 0)      # ends on the final state
    assert main[0] == 0 or len(main) == 1                              # starts at the start
    for k, i in enumerate(main[:-1]):
        assert abs(t[i] - k / fps) <= 0.5 / 240 + 1e-12      # nearest recorded sample
    assert np.all(idx[len(main):] == len(t) - 1)


def test_frame_schedule_rejects_bad_fps():
    with pytest.raises(InputError, match="fps"):
        frame_sample_indices(np.arange(3) / 240, 0.0)


# -- the MP4 ------------------------------------------------------------------------------------------
def test_mp4_decodes_with_expected_frames_and_size(mp4, bf_result):
    frames = _read_all(mp4.path)
    expected = int(round(bf_result.trajectory.t[-1] * FPS)) + 1
    assert mp4.frames == expected == len(frames) == len(mp4.sample_index) == len(mp4.ee_pixels_px)
    assert frames[0].shape == (HEIGHT, WIDTH, 3)
    assert mp4.path.read_bytes()[4:8] == b"ftyp"
    _not_blank(frames[-1])
    meta = iio.immeta(mp4.path, plugin="FFMPEG")
    assert meta["fps"] == pytest.approx(FPS)
    assert meta["codec"] == "h264"                       # a missing key is a failure, not a pass
    assert meta["pix_fmt"].startswith("yuv420p")         # what browsers and players decode
    assert tuple(meta["size"]) == (WIDTH, HEIGHT)


def _read_all(path):
    return [np.asarray(f) for f in iio.imiter(path, plugin="FFMPEG")]


def _keep_out(points_px: np.ndarray, centers_px: np.ndarray, radius_px: float) -> np.ndarray:
    """True for points at least radius_px from every centre."""
    if len(centers_px) == 0:
        return np.ones(len(points_px), dtype=bool)
    d = np.linalg.norm(points_px[:, None, :] - centers_px[None, :, :], axis=2)
    return d.min(axis=1) >= radius_px


def test_trail_pixels_are_red_where_the_end_effector_was(mp4, bf_result):
    frames = _read_all(mp4.path)
    traj = bf_result.trajectory
    record = TrialRecord.from_result(bf_result)
    overlay = TrialOverlay(record, CameraSpec(), WIDTH, HEIGHT)
    last = int(mp4.sample_index[-1])
    pts = project_world_to_pixels(traj.x[: last + 1], CameraSpec(), WIDTH, HEIGHT)
    np.testing.assert_allclose(overlay.ee_px[: last + 1], pts)
    np.testing.assert_allclose(mp4.ee_pixels_px, pts[mp4.sample_index])
    np.testing.assert_allclose(mp4.ee_pixels_px, ee_pixels_per_frame(bf_result, FPS, WIDTH, HEIGHT))
    scale = HEIGHT / REFERENCE_HEIGHT_PX
    keep = np.all((pts >= 0) & (pts < [WIDTH, HEIGHT]), axis=1)
    keep &= _keep_out(pts, pts[switch_indices(traj.mode)], (SWITCH_RING_RADIUS_PX + KEEP_OUT_PX) * scale)
    keep &= _keep_out(pts, pts[[last]], (EE_RING_RADIUS_PX + KEEP_OUT_PX) * scale)
    target = project_world_to_pixels(bf_result.scenario.target, CameraSpec(), WIDTH, HEIGHT)
    keep &= _keep_out(pts, target, (TARGET_RADIUS_PX + KEEP_OUT_PX) * scale)
    left, top, right, bottom = overlay.caption_box_px(caption_text(record, last))
    keep &= ~((pts[:, 0] <= right) & (pts[:, 1] <= bottom))
    assert keep.sum() > 0.5 * len(pts)                 # most of the trail is checked
    ij = np.floor(pts[keep]).astype(int)
    final = frames[-1]
    red_last = _red(final[ij[:, 1], ij[:, 0]])
    assert red_last.mean() >= MIN_RED_FRACTION, f"only {red_last.mean():.1%} of trail pixels red"
    # Away from the d_min sphere's drawn outline (itself reddish, and the trail runs along it
    # while following), nothing is red before the trail is drawn.
    sc = bf_result.scenario
    centre_px = project_world_to_pixels(sc.obstacles[0].center_world, CameraSpec(), WIDTH, HEIGHT)
    radius_px = np.mean(projected_radius_px(sc.obstacles[0].center_world, sc.d_min, CameraSpec(), WIDTH, HEIGHT))
    off_outline = np.abs(np.linalg.norm(pts[keep] - centre_px, axis=1) - radius_px) > 3 * KEEP_OUT_PX * scale
    assert off_outline.sum() > 50
    red_first = _red(frames[0][ij[:, 1], ij[:, 0]])
    assert red_first[off_outline].mean() < 0.1         # no trail yet at t = 0
    # Half way: the trail covers the path so far, and not the rest.
    mid = len(frames) // 2
    upto = int(mp4.sample_index[mid])
    checked = np.flatnonzero(keep)
    away_from_ee = _keep_out(pts[checked], pts[[upto]], (EE_RING_RADIUS_PX + KEEP_OUT_PX) * scale)
    drawn = (checked <= upto) & away_from_ee
    not_yet = (checked > upto) & away_from_ee & _keep_out(pts[checked], pts[: upto + 1], 2.0 * KEEP_OUT_PX)
    assert drawn.sum() > 50 and not_yet.sum() > 50
    red_mid = _red(frames[mid][ij[:, 1], ij[:, 0]])
    assert red_mid[drawn].mean() >= MIN_RED_FRACTION
    assert red_mid[not_yet & off_outline].mean() < 0.1


def test_tangent_lines_are_blue_while_following(bf_result):
    """The pixels that the tangent lines change are blue, and lie on the projected tangent segments."""
    traj = bf_result.trajectory
    last = len(traj) - 1
    record = TrialRecord.from_result(bf_result)
    frame = np.full((HEIGHT, WIDTH, 3), 255, dtype=np.uint8)
    best = None
    for name in ("side", "top", "oblique"):      # the camera that sees the detour best (not edge-on)
        cam = CAMERA_PRESETS[name]
        with_tangents = TrialOverlay(record, cam, WIDTH, HEIGHT).draw(frame, last)
        without = TrialOverlay(record, cam, WIDTH, HEIGHT, OverlayStyle(tangents=False)).draw(frame, last)
        changed = np.any(with_tangents != without, axis=2)
        if best is None or changed.sum() > best[0].sum():
            best = (changed, with_tangents, cam)
    changed, with_tangents, cam = best
    assert changed.sum() > 20
    rgb = with_tangents[changed].astype(int)
    assert np.mean((rgb[:, 2] > 150) & (rgb[:, 0] < 100) & (rgb[:, 1] < 100)) > 0.9
    following = np.flatnonzero(traj.mode == int(Mode.FOLLOW_BOUNDARY))
    drawn = following[following % TANGENT_EVERY_STEPS == 0]
    s = np.linspace(0.0, 1.0, 25)[:, None, None]
    seg = traj.x[drawn][None] + s * TANGENT_LENGTH_M * traj.tangent[drawn][None]      # (25, D, 3)
    seg_px = project_world_to_pixels(seg.reshape(-1, 3), cam, WIDTH, HEIGHT)
    v, u = np.nonzero(changed)
    near = _keep_out(np.column_stack([u + 0.5, v + 0.5]), seg_px, 3.0)
    assert np.mean(~near) > 0.95                       # every changed pixel is on a tangent line


def test_gif_beside_mp4_decodes(mp4, bf_result):
    gif = mp4.gif
    assert gif is not None and gif.path.suffix == ".gif" and gif.path.exists()
    frames = iio.imread(gif.path, index=None)
    assert frames.shape[0] == gif.frames == int(round(bf_result.trajectory.t[-1] * 5.0)) + 1
    assert frames.shape[1:3] == (HEIGHT // 2, WIDTH // 2)
    _not_blank(frames[-1][..., :3])
    assert gif.path.stat().st_size < mp4.path.stat().st_size * 5


def test_point_sim_renders_without_arm(tmp_path):
    result = armbug.run_trial(armbug.seed_scenario(1), sim="point")
    assert result.trajectory.q.shape[1] == 0
    info = render_trial_video(result, tmp_path / "point.gif", gif_fps=4.0, width=320, height=240, gif_scale=1.0)
    frames = iio.imread(info.path, index=None)[..., :3]
    assert frames.shape == (info.frames, 240, 320, 3)
    assert info.frames == int(round(result.trajectory.t[-1] * 4.0)) + 1
    _not_blank(frames[-1])
    pts = project_world_to_pixels(result.trajectory.x, CameraSpec(), 320, 240)
    ij = np.floor(pts[len(pts) // 4: len(pts) // 2]).astype(int)          # a stretch away from markers
    assert _red(frames[-1][ij[:, 1], ij[:, 0]]).mean() >= 0.9


def test_bad_output_and_size(bf_result, tmp_path):
    with pytest.raises(InputError, match="must end in"):
        render_trial_video(bf_result, tmp_path / "x.avi")
    with pytest.raises(InputError, match="even"):
        render_trial_video(bf_result, tmp_path / "x.mp4", width=321, height=240)
    assert not list(tmp_path.iterdir())                 # nothing half-written


def test_caption_names_planner_mode_and_time(bf_result):
    record = TrialRecord.from_result(bf_result)
    text = caption_text(record, len(bf_result.trajectory) - 1)
    assert "boundary-following" in text and "GO_TO_GOAL" in text and "reached" in text
    assert f"{bf_result.trajectory.t[-1]:5.2f} s" in text
    i = int(np.flatnonzero(bf_result.trajectory.mode == int(Mode.FOLLOW_BOUNDARY))[0])
    assert "FOLLOW_BOUNDARY" in caption_text(record, i)
    assert "FOLLOW_BOUNDARY" not in caption_text(record, i - 1)       # the caption switches with the mode
    assert math.isfinite(record.duration_s)
    assert record.duration_s == pytest.approx(bf_result.trajectory.t[-1], rel=1e-12)
