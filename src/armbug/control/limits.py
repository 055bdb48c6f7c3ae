"""Joint limits as per-step velocity bounds."""

from __future__ import annotations

import numpy as np

from ..core import iiwa

POSITION_MARGIN_RAD = 0.02
"""Joints stop this far inside their position limits [rad]."""
POSITION_DAMPER_GAIN_1_S = 5.0
"""Velocity damper: the speed towards a position limit is at most gain x remaining room [1/s]."""
SPEED_LIMIT_SAFETY = 0.99
"""Commands are scaled to this fraction of the speed limit, so that the dynamic simulation's
velocity motors stay within the datasheet limit: they overshoot by up to ~0.5 % when the QP's
command jumps between active constraints (measured on clutter seed 42)."""


def position_damper_bounds(q_rad: np.ndarray, timestep_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocity bounds (7,), (7,) [rad/s] from the position limits: a velocity damper,
    capped so that one step cannot cross the margin. Always lower <= 0 <= upper, so a joint
    already outside the margin may only move back inside."""
    room_low = q_rad - (iiwa.JOINT_LOWER_RAD + POSITION_MARGIN_RAD)    # >= 0 inside
    room_high = (iiwa.JOINT_UPPER_RAD - POSITION_MARGIN_RAD) - q_rad
    rate = min(POSITION_DAMPER_GAIN_1_S, 1.0 / timestep_s)
    return np.minimum(-rate * room_low, 0.0), np.maximum(rate * room_high, 0.0)


def scale_to_speed_limits(qd_rad_s: np.ndarray,
                          speed_limit_rad_s: np.ndarray = iiwa.JOINT_SPEED_LIMIT_RAD_S,
                          ) -> tuple[np.ndarray, float]:
    """qd scaled as a whole (direction kept) so no joint exceeds its speed limit; and the scale."""
    ratio = float(np.max(np.abs(qd_rad_s) / speed_limit_rad_s)) / SPEED_LIMIT_SAFETY
    if ratio <= 1.0:
        return qd_rad_s, 1.0
    return qd_rad_s / ratio, 1.0 / ratio
