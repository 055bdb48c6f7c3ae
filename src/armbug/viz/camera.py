"""A pinhole camera for headless rendering and the matching world -> pixel projection.

`CameraSpec` holds an orbit camera (target, distance, yaw, pitch, roll, vertical field of
view, clip planes) in PyBullet's convention. Its view and projection matrices are the ones
passed to `pybullet.getCameraImage`, so `project_world_to_pixels` puts a world point on the
pixel where PyBullet renders it. Matrices are column-major 16-tuples in PyBullet/OpenGL;
here they are (4, 4) numpy arrays acting on column vectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..core.errors import InputError
from ..core.scenario import PLANE_X_M
from ..robots._pybullet import pb

Z_UP_AXIS = 2
"""PyBullet's `upAxisIndex` for a z-up world."""
DEFAULT_TARGET_WORLD = (PLANE_X_M, 0.0, 0.5)
"""Where the default camera looks [m]: the middle of the seed's x = -0.4 task plane."""
DEFAULT_DISTANCE_M = 1.1
DEFAULT_YAW_DEG = -90.0
"""Yaw -90 deg puts the camera on the -x side, looking along +x at the x = -0.4 plane (as the GUI
camera in viz/debug.py); world +y then points to the image's left."""
DEFAULT_PITCH_DEG = -5.0
DEFAULT_FOV_DEG = 60.0
"""Vertical field of view [deg]."""
DEFAULT_NEAR_M = 0.05
DEFAULT_FAR_M = 10.0
MIN_VIEW_DEPTH_M = 1e-6
"""Points closer to the camera plane than this [m] (or behind it) project to NaN."""


@dataclass(frozen=True)
class CameraSpec:
    """An orbit camera round `target_world` [m] at `distance_m` [m]; angles in degrees."""

    target_world: tuple[float, float, float] = field(default=DEFAULT_TARGET_WORLD)
    distance_m: float = DEFAULT_DISTANCE_M
    yaw_deg: float = DEFAULT_YAW_DEG
    pitch_deg: float = DEFAULT_PITCH_DEG
    roll_deg: float = 0.0
    fov_deg: float = DEFAULT_FOV_DEG
    near_m: float = DEFAULT_NEAR_M
    far_m: float = DEFAULT_FAR_M

    def __post_init__(self) -> None:
        values = np.array([*self.target_world, self.distance_m, self.yaw_deg, self.pitch_deg,
                           self.roll_deg, self.fov_deg, self.near_m, self.far_m], dtype=float)
        if len(self.target_world) != 3 or not np.all(np.isfinite(values)):
            raise InputError("camera", "target_world must be 3 finite numbers and every angle/distance finite")
        if self.distance_m <= 0.0:
            raise InputError("camera.distance_m", f"must be > 0 [m], got {self.distance_m}")
        if not 0.0 < self.fov_deg < 180.0:
            raise InputError("camera.fov_deg", f"must be in (0, 180) [deg], got {self.fov_deg}")
        if not 0.0 < self.near_m < self.far_m:
            raise InputError("camera.near_m", f"need 0 < near_m < far_m, got {self.near_m}, {self.far_m}")

    def with_(self, **changes: object) -> CameraSpec:
        """A copy with some fields changed (e.g. `yaw_deg=-60`)."""
        return replace(self, **changes)  # type: ignore[arg-type]

    # -- matrices, as PyBullet takes them -----------------------------------------------------
    def view_matrix_list(self) -> list[float]:
        """The 16 floats (column-major) for getCameraImage's `viewMatrix`."""
        return list(pb.computeViewMatrixFromYawPitchRoll(
            list(self.target_world), self.distance_m, self.yaw_deg, self.pitch_deg, self.roll_deg, Z_UP_AXIS))

    def projection_matrix_list(self, width_px: int, height_px: int) -> list[float]:
        """The 16 floats (column-major) for getCameraImage's `projectionMatrix`."""
        return list(pb.computeProjectionMatrixFOV(self.fov_deg, width_px / height_px, self.near_m, self.far_m))

    def view_matrix(self) -> NDArray[np.float64]:
        """World -> camera (4, 4)."""
        return np.reshape(self.view_matrix_list(), (4, 4), order="F")

    def projection_matrix(self, width_px: int, height_px: int) -> NDArray[np.float64]:
        """Camera -> clip space (4, 4)."""
        return np.reshape(self.projection_matrix_list(width_px, height_px), (4, 4), order="F")

    def eye_world(self) -> NDArray[np.float64]:
        """Camera position [m], shape (3,)."""
        view = self.view_matrix()
        return np.asarray(-view[:3, :3].T @ view[:3, 3], dtype=np.float64)

    def right_up_world(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The image's right and up directions in the world frame (unit, (3,) each)."""
        view = self.view_matrix()
        return view[0, :3].copy(), view[1, :3].copy()


CAMERA_PRESETS: dict[str, CameraSpec] = {
    "side": CameraSpec(),
    "oblique": CameraSpec(yaw_deg=-130.0, pitch_deg=-28.0, distance_m=1.2, target_world=(-0.45, 0.0, 0.45)),
    "top": CameraSpec(pitch_deg=-89.0, distance_m=1.6, target_world=(PLANE_X_M, 0.0, 0.4)),
    "wide": CameraSpec(distance_m=1.8, target_world=(-0.2, 0.0, 0.55)),
}
"""Named cameras: `side` (the default: from -x at the x = -0.4 plane, which sees a detour that
leaves the plane edge-on), `oblique` (from -x and -y, above: shows detours out of the plane, such
as the `away` tangent's), `top` (from above) and `wide` (the whole arm)."""


def camera_preset(name: str) -> CameraSpec:
    """The preset called `name`; InputError naming the choices otherwise."""
    if name not in CAMERA_PRESETS:
        raise InputError("camera", f"unknown camera preset {name!r}; use one of {sorted(CAMERA_PRESETS)}")
    return CAMERA_PRESETS[name]


def project_world_to_pixels(points_world: NDArray[np.float64], camera: CameraSpec, width_px: int,
                            height_px: int) -> NDArray[np.float64]:
    """Pixel coordinates (N, 2) [px] of world points (N, 3) [m]: column u from the left, row v from
    the top, pixel centres at integer + 0.5 (so `int(u)`, `int(v)` index the image array as
    `image[int(v), int(u)]`). Points behind the camera give NaN."""
    pts = np.atleast_2d(np.asarray(points_world, dtype=float))
    if pts.shape[-1] != 3:
        raise InputError("points_world", f"must have shape (N, 3), got {pts.shape}")
    homog = np.hstack([pts, np.ones((len(pts), 1))])                             # (N, 4)
    clip = homog @ (camera.projection_matrix(width_px, height_px) @ camera.view_matrix()).T  # (N, 4)
    w = clip[:, 3]
    out = np.full((len(pts), 2), np.nan)
    ok = w > MIN_VIEW_DEPTH_M
    ndc = clip[ok, :2] / w[ok, None]
    out[ok, 0] = (ndc[:, 0] + 1.0) * 0.5 * width_px
    out[ok, 1] = (1.0 - ndc[:, 1]) * 0.5 * height_px
    return out


def projected_radius_px(center_world: NDArray[np.float64], radius_m: float, camera: CameraSpec, width_px: int,
                        height_px: int) -> tuple[float, float]:
    """Half-axes (horizontal, vertical) [px] of a ball's image, from the projection of its centre
    offset by the radius along the image's right and up directions (exact on the optical axis,
    a close approximation elsewhere at these fields of view)."""
    right, up = camera.right_up_world()
    c = np.asarray(center_world, dtype=float)
    px = project_world_to_pixels(np.array([c, c + radius_m * right, c + radius_m * up]), camera,
                                 width_px, height_px)
    return float(np.linalg.norm(px[1] - px[0])), float(np.linalg.norm(px[2] - px[0]))


def render_rgb(client_id: int, camera: CameraSpec, width_px: int, height_px: int) -> NDArray[np.uint8]:
    """PyBullet client `client_id`'s scene through `camera`, rendered headless by the CPU
    renderer: (height_px, width_px, 3) uint8 RGB, row 0 at the top."""
    _, _, rgba, _, _ = pb.getCameraImage(width_px, height_px, camera.view_matrix_list(),
                                         camera.projection_matrix_list(width_px, height_px),
                                         renderer=pb.ER_TINY_RENDERER, flags=pb.ER_NO_SEGMENTATION_MASK,
                                         physicsClientId=client_id)
    return np.copy(np.reshape(np.asarray(rgba, dtype=np.uint8), (height_px, width_px, 4))[:, :, :3])
