"""The joint reference that brings the arm into a pose target's goal configuration near the target.

The orientation task alone (the QP's rotation-vector cost) turns the EE along the shortest way,
and joint limits, the self-clearance rows and the position task hold it in local minima (the
Panda's hidden draws deadlocked at 34-104 deg). Near the target the QP also gets a joint
reference towards q_goal, a clear configuration at the target position and orientation
(robots.pose_ik): qd_ref = k (q_goal - q), scaled into a fraction of the speed limits, with a
weight that ramps from 0 at RAMP_START_M [m] from the target to the full weight at RAMP_FULL_M.
Near q_goal, J (q_goal - q) ~ the remaining EE displacement: the reference and the position task
agree there. It is a cost term, so every clearance row (obstacles, self) still binds over it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

RAMP_START_M = 0.15
"""The reference's weight is 0 farther than this from the target [m]."""
RAMP_FULL_M = 0.05
"""... and the full POSE_REFERENCE_WEIGHT within this [m]."""
POSE_REFERENCE_WEIGHT = 1.0
"""The full weight [m^2/rad^2] of 1/2 w |qd - qd_ref|^2, the position task's own scale (as the
QP's JOINT_REFERENCE_WEIGHT for a tracked plan)."""
POSE_REFERENCE_GAIN_1_S = 2.0
"""k: the reference's joint speed per rad of joint error [1/s]."""
POSE_REFERENCE_SPEED_FRACTION = 0.5
"""The reference keeps within this fraction of every joint's speed limit (scaled as a whole)."""


@dataclass(frozen=True)
class PoseReference:
    """q_goal [rad] (n,) and the joints' speed limits [rad/s] (n,)."""

    q_goal_rad: NDArray[np.float64]
    speed_limit_rad_s: NDArray[np.float64]

    def weight(self, distance_to_target_m: float) -> float:
        """The ramped weight at this EE distance [m] from the target."""
        ramp = (RAMP_START_M - distance_to_target_m) / (RAMP_START_M - RAMP_FULL_M)
        return POSE_REFERENCE_WEIGHT * min(1.0, max(0.0, ramp))

    def reference(self, q_rad: NDArray[np.float64]) -> NDArray[np.float64]:
        """qd_ref [rad/s] (n,) at q [rad]."""
        qd: NDArray[np.float64] = POSE_REFERENCE_GAIN_1_S * (self.q_goal_rad - np.asarray(q_rad, dtype=float))
        peak = float(np.max(np.abs(qd) / self.speed_limit_rad_s))
        if peak > POSE_REFERENCE_SPEED_FRACTION:
            qd *= POSE_REFERENCE_SPEED_FRACTION / peak
        return qd
