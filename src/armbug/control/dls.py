"""Damped least squares (resolved-rate) velocity controller, the write-up's IK velocity control.

qd = J^T (J J^T + lambda^2 I)^-1 v, with lambda growing near singularities (Nakamura and
Hanafusa): lambda^2 = lambda_max^2 (1 - (w / w_0)^2) when the manipulability
w = sqrt(det(J J^T)) falls below w_0, else 0. Joints whose position-limit damper binds are
clamped and the rest re-solved for what remains of v; finally the whole vector is scaled
so that no joint exceeds its datasheet speed (direction kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import robot
from ..errors import InputError
from .base import ControlInput, ControlOutput, Controller
from .limits import position_damper_bounds, scale_to_speed_limits

DAMPING_MAX_M = 0.05
"""lambda_max [m]."""
MANIPULABILITY_THRESHOLD_M3 = 0.005
"""w_0 [m^3]: damping starts below this manipulability (seed poses have w ~ 0.02 to 0.06)."""
IDENTITY_3 = np.eye(3)


@dataclass(frozen=True)
class DlsParams:
    damping_max: float = DAMPING_MAX_M
    manipulability_threshold: float = MANIPULABILITY_THRESHOLD_M3

    def __post_init__(self) -> None:
        for name in ("damping_max", "manipulability_threshold"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise InputError(f"dls.{name}", f"must be a finite number >= 0, got {value}")


def damped_pseudo_inverse(jac: np.ndarray, params: DlsParams) -> np.ndarray:
    """J^T (J J^T + lambda^2 I)^-1, shape (n, 3), with the manipulability-dependent lambda."""
    jjt = jac @ jac.T
    det = float(np.linalg.det(jjt))
    w = math.sqrt(max(det, 0.0))
    lam2 = 0.0
    w0 = params.manipulability_threshold
    if w < w0:
        lam2 = params.damping_max**2 * (1.0 - (w / w0) ** 2)
    return jac.T @ np.linalg.inv(jjt + lam2 * IDENTITY_3)


class DlsController(Controller):
    """See the module docstring."""

    name = "dls"

    def __init__(self, params: DlsParams | None = None) -> None:
        self.params = DlsParams() if params is None else params

    def compute(self, inp: ControlInput) -> ControlOutput:
        jac = inp.ee_jacobian                                      # (3, 7)
        lower, upper = position_damper_bounds(inp.q_rad, inp.timestep_s)
        qd = damped_pseudo_inverse(jac, self.params) @ inp.v_des_world
        locked = np.zeros(robot.NUM_JOINTS, dtype=bool)
        for _ in range(robot.NUM_JOINTS):
            # Position limits: clamp the joints whose damper binds and re-solve the others.
            outside = ((qd < lower) | (qd > upper)) & ~locked
            if not outside.any():
                break
            locked |= outside
            qd_locked = np.where(locked, np.clip(qd, lower, upper), 0.0)
            residual = inp.v_des_world - jac @ qd_locked
            free_jac = jac * ~locked                               # locked columns zeroed
            qd = qd_locked + damped_pseudo_inverse(free_jac, self.params) @ residual
        if locked.any():
            qd = np.clip(qd, lower, upper)
        qd, scale = scale_to_speed_limits(qd)
        return ControlOutput(qd, speed_scale=scale)
