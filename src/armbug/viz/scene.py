"""A replay scene: the arm and the obstacles in their own PyBullet DIRECT client, posed from a
recorded trajectory and rendered with PyBullet's CPU renderer (ER_TINY_RENDERER).

The arm is an `ArmSimulation(obstacles, "kinematic")` teleported with `reset(q)`; the point sim
(q of shape (T, 0)) gets a client with the obstacles only. Obstacles get visual bodies here (the
simulation gives them none in DIRECT mode) so they render with depth, and so does a floor.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..core import iiwa
from ..core.obstacles import Obstacle
from ..core.robot_spec import RobotSpec
from ..robots import ArmSimulation
from ..robots._pybullet import pb
from ..robots.bodies import create_visual_shape
from .camera import CameraSpec, render_rgb

POINT_OBSTACLE_VISUAL_RADIUS_M = 0.012
"""A point obstacle is drawn as a ball this big [m] (it has no size of its own)."""
FLOOR_HALF_EXTENT_M = 1.5
FLOOR_THICKNESS_M = 0.002
FLOOR_RGBA = (0.82, 0.84, 0.86, 1.0)
BASE_LINK = -1
INVISIBLE_RGBA = (1.0, 1.0, 1.0, 0.0)


class ReplayScene:
    """Pose the arm at recorded configurations and render or read its link frames."""

    def __init__(self, obstacles: Sequence[Obstacle], with_arm: bool = True, floor: bool = True,
                 spec: RobotSpec | None = None) -> None:
        self.obstacles = [o.clone() for o in obstacles]
        self._sim: ArmSimulation | None = None
        self.spec = iiwa.IIWA14 if spec is None else spec
        """The arm drawn (default the iiwa; a record's own: `TrialRecord.arm_spec`)."""
        if with_arm:
            self._sim = ArmSimulation(self.obstacles, "kinematic", spec=self.spec)
            self._cid = self._sim.client_id
            for body in self._sim.obstacle_ids:      # its collision-only bodies would z-fight with ours
                pb.changeVisualShape(body, BASE_LINK, rgbaColor=INVISIBLE_RGBA, physicsClientId=self._cid)
        else:
            self._cid = pb.connect(pb.DIRECT)
            if self._cid < 0:
                raise RuntimeError("could not connect to PyBullet")
        self._obstacle_visuals = [self._add_visual(o) for o in self.obstacles]
        if floor:
            self._add_floor()

    @property
    def has_arm(self) -> bool:
        """True when the scene shows the arm (False: obstacles only, the point sim)."""
        return self._sim is not None

    @property
    def client_id(self) -> int:
        """The scene's own PyBullet client id."""
        return self._cid

    def _add_visual(self, obstacle: Obstacle) -> int:
        visual = create_visual_shape(pb, self._cid, obstacle, point_radius_m=POINT_OBSTACLE_VISUAL_RADIUS_M)
        return int(pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=visual,
                                      basePosition=obstacle.center_world.tolist(),
                                      baseOrientation=obstacle.orientation_xyzw.tolist(), physicsClientId=self._cid))

    def _add_floor(self) -> None:
        half = [FLOOR_HALF_EXTENT_M, FLOOR_HALF_EXTENT_M, FLOOR_THICKNESS_M]
        visual = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=FLOOR_RGBA,
                                      physicsClientId=self._cid)
        pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=visual,
                           basePosition=[0.0, 0.0, -FLOOR_THICKNESS_M], physicsClientId=self._cid)

    # -- posing ---------------------------------------------------------------------------------
    def set_state(self, q_rad: NDArray[np.float64] | None,
                  obstacle_centers_world: Sequence[NDArray[np.float64]] | None = None) -> None:
        """Teleport the arm to q [rad] (ignored without an arm) and the obstacles to their centres [m]."""
        if self._sim is not None and q_rad is not None and len(q_rad):
            self._sim.reset(np.asarray(q_rad, dtype=float))
        if obstacle_centers_world is not None:
            for body, obstacle, center in zip(self._obstacle_visuals, self.obstacles, obstacle_centers_world):
                pb.resetBasePositionAndOrientation(body, np.asarray(center).tolist(),
                                                   obstacle.orientation_xyzw.tolist(), physicsClientId=self._cid)

    def link_frames_world(self) -> NDArray[np.float64]:
        """World positions [m] of the base and of the chain's links' URDF frames (the child of each
        controlled joint, then the EE link), shape (n + 1 or n + 2, 3); the last row is the
        end-effector point. Empty (0, 3) without an arm."""
        if self._sim is None:
            return np.zeros((0, 3))
        cid, body = self._cid, self._sim.robot_id
        # getBasePositionAndOrientation gives the base's inertial frame; its URDF frame is that
        # times the inverse of the inertial offset (getDynamicsInfo's local inertial pose).
        com_pos, com_orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        info = pb.getDynamicsInfo(body, BASE_LINK, physicsClientId=cid)
        inv_pos, inv_orn = pb.invertTransform(info[3], info[4])
        base, _ = pb.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
        links = list(self.spec.joint_indices)
        if self.spec.ee_link_index not in links:
            links.append(self.spec.ee_link_index)
        states = pb.getLinkStates(body, links, computeForwardKinematics=True, physicsClientId=cid)
        return np.array([base, *[s[4] for s in states]])

    # -- rendering ------------------------------------------------------------------------------
    def render_rgb(self, camera: CameraSpec, width_px: int, height_px: int) -> NDArray[np.uint8]:
        """The scene through `camera`: (height_px, width_px, 3) uint8 RGB, row 0 at the top."""
        return render_rgb(self._cid, camera, width_px, height_px)

    def render_segmentation(self, camera: CameraSpec, width_px: int, height_px: int) -> NDArray[np.int32]:
        """PyBullet's segmentation mask (height, width) int: body id + (link index + 1) << 24, -1 empty."""
        _, _, _, _, seg = pb.getCameraImage(width_px, height_px, camera.view_matrix_list(),
                                            camera.projection_matrix_list(width_px, height_px),
                                            renderer=pb.ER_TINY_RENDERER,
                                            flags=pb.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
                                            physicsClientId=self._cid)
        return np.reshape(np.asarray(seg, dtype=np.int32), (height_px, width_px))

    @property
    def robot_id(self) -> int | None:
        """The arm's PyBullet body id (None without an arm)."""
        return None if self._sim is None else self._sim.robot_id

    def close(self) -> None:
        """Disconnect the scene's PyBullet client (idempotent)."""
        if self._sim is not None:
            self._sim.close()
            self._sim = None
            self._cid = -1
        elif self._cid >= 0:
            pb.disconnect(physicsClientId=self._cid)
            self._cid = -1

    def __enter__(self) -> ReplayScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
