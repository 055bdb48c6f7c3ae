"""Facts about the simulated KUKA LBR iiwa 14 R820 (pybullet_data's kuka_iiwa/model.urdf).

Pure numbers (no PyBullet): the controllers, metrics and simulations all read the joint
limits from here, through the `RobotSpec` the simulation carries."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

URDF_PATH = "kuka_iiwa/model.urdf"
NUM_JOINTS = 7
JOINT_INDICES = tuple(range(NUM_JOINTS))
EE_LINK_INDEX = 6
"""The end-effector point is the world position of this link's URDF frame."""

JOINT_LOWER_RAD = np.array([-2.96705972839, -2.09439510239, -2.96705972839, -2.09439510239,
                            -2.96705972839, -2.09439510239, -3.05432619099])
JOINT_UPPER_RAD = -JOINT_LOWER_RAD
JOINT_SPEED_LIMIT_DEG_S = np.array([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0])
"""iiwa 14 R820 datasheet joint speeds [deg/s]. The URDF's 10 rad/s is not a real limit."""
JOINT_SPEED_LIMIT_RAD_S = np.deg2rad(JOINT_SPEED_LIMIT_DEG_S)
JOINT_EFFORT_NM = np.full(NUM_JOINTS, 300.0)
"""Motor force used by the dynamic simulation's velocity motors: the URDF effort [N m]."""

HOME_Q_RAD = np.array([0.0, -0.6, 0.0, 1.4, 0.0, -0.9, 0.0])
"""Rest configuration the IK starts from and is pulled towards (elbow up, leaning to -x)."""

EE_LINK_REACH_MESH_M = 0.056
"""How far the end-effector link's mesh (kuka_iiwa/meshes/link_7.stl) reaches from the EE
point [m] (measured: 0.0557; tests/test_qp.py checks it): when the EE point keeps d_min, this
link keeps d_min - this."""
EE_LINK_REACH_CAPSULE_M = 0.062
"""The same reach of the end-effector link's conservative capsule (robots/link_capsules.py,
measured 0.0614 with its 2 mm pad; tests/test_qp.py checks it) [m]."""

SHOULDER_WORLD_M = np.array([0.0, 0.0, 0.36])
"""Joint 2's axis (the shoulder) in the world frame [m]: 0.1575 + 0.2025 above the base."""


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """A serial arm's joint limits and reference facts, all arrays of shape (num_joints,)."""

    name: str
    joint_lower_rad: NDArray[np.float64]
    joint_upper_rad: NDArray[np.float64]
    joint_speed_limit_rad_s: NDArray[np.float64]
    home_q_rad: NDArray[np.float64]
    ee_link_index: int

    @property
    def num_joints(self) -> int:
        """Number of actuated joints."""
        return int(self.joint_lower_rad.size)


IIWA14 = RobotSpec(name="iiwa", joint_lower_rad=JOINT_LOWER_RAD, joint_upper_rad=JOINT_UPPER_RAD,
                   joint_speed_limit_rad_s=JOINT_SPEED_LIMIT_RAD_S, home_q_rad=HOME_Q_RAD,
                   ee_link_index=EE_LINK_INDEX)
"""The simulated iiwa 14 R820."""
