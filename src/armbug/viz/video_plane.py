"""Video of a 2-D trial from above: the Husky of pybullet_data (posed from the recorded base
pose; the point robot: a small disc) on a ground plane with the 1 m tall obstacles, rendered by
PyBullet's CPU renderer through a camera fitted over the scene, with the reference point's
trail coloured by mode, the target and a caption drawn on top (Pillow).

`render_plane_frames` is what `video.render_trial_frames` yields for a 2-D record.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from ..core import husky
from ..planners import Mode
from ..robots._pybullet import pb
from ..robots.bodies import create_obstacle_body
from ..robots.husky import quiet_native_output
from .camera import CameraSpec, project_world_to_pixels, render_rgb
from .records import TrialRecord, frame_sample_indices

TOP_PITCH_DEG = -89.9
"""Straight down (PyBullet's orbit camera cannot look exactly along -z)."""
FIT_MARGIN = 1.15
"""The camera sees the scene's extent times this."""
TRAIL_Z_M = 0.05
"""The trail is drawn at this height [m] (above the ground, below the robot's top)."""
POINT_ROBOT_RADIUS_M = 0.1
TRAIL_RGB = {int(Mode.GO_TO_GOAL): (214, 39, 40), int(Mode.FOLLOW_BOUNDARY): (31, 119, 180)}
TRAIL_WIDTH_PX = 2
TARGET_RGB = (0, 0, 0)
TARGET_RADIUS_PX = 5
CAPTION_RGB = (20, 20, 20)


def plane_camera(record: TrialRecord, width_px: int, height_px: int) -> CameraSpec:
    """A camera straight above the scene's centre that fits start, target, obstacles and path."""
    sc = record.scenario
    reach = max(o.bounding_radius_m for o in sc.obstacles) + sc.d_min
    pts = np.vstack([record.trajectory.x, sc.start, sc.target,
                     *[o.center_world + s * reach for o in sc.obstacles for s in (-1.0, 1.0)]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center = 0.5 * (lo + hi)
    fov_deg = 60.0
    half_v = 0.5 * FIT_MARGIN * max(float(hi[1] - lo[1]), float(hi[0] - lo[0]) * height_px / width_px)
    distance = half_v / math.tan(math.radians(0.5 * fov_deg))
    return CameraSpec(target_world=(float(center[0]), float(center[1]), 0.0), distance_m=distance,
                      yaw_deg=0.0, pitch_deg=TOP_PITCH_DEG, fov_deg=fov_deg, far_m=3.0 * distance)


class PlaneScene:
    """Ground, obstacles and the robot in their own PyBullet DIRECT client."""

    def __init__(self, record: TrialRecord) -> None:
        self._cid = cid = pb.connect(pb.DIRECT)
        if cid < 0:
            raise RuntimeError("could not connect to PyBullet")
        import pybullet_data  # type: ignore[import-untyped, unused-ignore]

        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        pb.loadURDF("plane.urdf", physicsClientId=cid)
        for obstacle in record.scenario.obstacles:
            create_obstacle_body(pb, cid, obstacle, visual=True)
        self.wheeled = record.trajectory.pose.shape[1] == 3
        if self.wheeled:
            with quiet_native_output():
                self.robot_id = pb.loadURDF(husky.URDF_PATH, physicsClientId=cid)
        else:
            visual = pb.createVisualShape(pb.GEOM_CYLINDER, radius=POINT_ROBOT_RADIUS_M, length=0.05,
                                          rgbaColor=(0.1, 0.1, 0.1, 1.0), physicsClientId=cid)
            self.robot_id = pb.createMultiBody(baseMass=0.0, baseVisualShapeIndex=visual, physicsClientId=cid)

    def pose_robot(self, record: TrialRecord, i: int) -> None:
        """Put the robot where it was at trajectory row i."""
        traj = record.trajectory
        if self.wheeled:
            x, y, yaw = traj.pose[i].tolist()
            position, quat = [x, y, 0.0], pb.getQuaternionFromEuler([0.0, 0.0, yaw])
        else:
            position, quat = [*traj.x[i].tolist(), 0.025], [0.0, 0.0, 0.0, 1.0]
        pb.resetBasePositionAndOrientation(self.robot_id, position, quat, physicsClientId=self._cid)

    def render_rgb(self, camera: CameraSpec, width_px: int, height_px: int) -> NDArray[np.uint8]:
        """(height, width, 3) uint8 RGB through the camera."""
        return render_rgb(self._cid, camera, width_px, height_px)

    def close(self) -> None:
        """Disconnect the client."""
        pb.disconnect(physicsClientId=self._cid)


def _draw(frame: NDArray[np.uint8], record: TrialRecord, i: int, trail_px: NDArray[np.float64],
          target_px: NDArray[np.float64], caption: str) -> NDArray[np.uint8]:
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    modes = record.trajectory.mode
    for k in range(1, i + 1):
        if np.all(np.isfinite(trail_px[k - 1:k + 1])):
            draw.line([tuple(trail_px[k - 1]), tuple(trail_px[k])], fill=TRAIL_RGB.get(int(modes[k]), (0, 0, 0)),
                      width=TRAIL_WIDTH_PX)
    u, v = target_px.tolist()
    draw.ellipse([u - TARGET_RADIUS_PX, v - TARGET_RADIUS_PX, u + TARGET_RADIUS_PX, v + TARGET_RADIUS_PX],
                 outline=TARGET_RGB, width=2)
    draw.multiline_text((8, 6), caption, fill=CAPTION_RGB)
    return np.asarray(image, dtype=np.uint8)


def render_plane_frames(record: TrialRecord, fps: float, width_px: int, height_px: int,
                        hold_s: float, caption: object) -> Iterator[NDArray[np.uint8]]:
    """Every frame of the top-down video (see the module docstring); `caption(record, i)` -> str."""
    camera = plane_camera(record, width_px, height_px)
    traj = record.trajectory
    lifted = np.column_stack([traj.x, np.full(len(traj), TRAIL_Z_M)])
    trail_px = project_world_to_pixels(lifted, camera, width_px, height_px)
    target_px = project_world_to_pixels(np.array([[*record.scenario.target.tolist(), TRAIL_Z_M]]), camera,
                                        width_px, height_px)[0]
    scene = PlaneScene(record)
    try:
        for i in frame_sample_indices(traj.t, fps, hold_s):
            scene.pose_robot(record, int(i))
            frame = scene.render_rgb(camera, width_px, height_px)
            yield _draw(frame, record, int(i), trail_px, target_px, caption(record, int(i)))  # type: ignore[operator]
    finally:
        scene.close()
