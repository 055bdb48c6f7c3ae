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

from ..core.errors import InputError
from ..core.iiwa import IIWA14, RobotSpec
from .base import ControlInput, Controller, ControlOutput
from .constraints import JointPositionLimit, JointSpeedLimit

DAMPING_MAX_M = 0.05
"""lambda_max [m]."""
MANIPULABILITY_THRESHOLD_M3 = 0.005
"""w_0 [m^3]: damping starts below this manipulability (seed poses have w ~ 0.02 to 0.06)."""
IDENTITY_3 = np.eye(3)


@dataclass(frozen=True)
class DlsParams:
    """lambda_max [m] and the manipulability w_0 [m^3] below which damping starts."""

    damping_max: float = DAMPING_MAX_M
    manipulability_threshold: float = MANIPULABILITY_THRESHOLD_M3

    def __post_init__(self) -> None:
        for name in ("damping_max", "manipulability_threshold"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise InputError(f"dls.{name}", f"must be a finite number >= 0, got {value}")


def _solve_sym3(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """Solve the symmetric 3x3 system a y = b by cofactors; also return det(a).

    A closed form: at 3x3, numpy's LAPACK call costs more than the arithmetic."""
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a.tolist()
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0.0:
        return np.zeros(3), 0.0
    b0, b1, b2 = b.tolist()
    y = np.array([(c00 * b0 + c01 * b1 + c02 * b2) / det,
                  (c01 * b0 + c11 * b1 + c12 * b2) / det,
                  (c02 * b0 + c12 * b1 + c22 * b2) / det])
    return y, det


def dls_solve(jac: np.ndarray, v: np.ndarray, params: DlsParams) -> np.ndarray:
    """qd = J^T (J J^T + lambda^2 I)^-1 v, shape (n,), with the manipulability-dependent lambda."""
    jjt = jac @ jac.T                                             # (3, 3)
    y, det = _solve_sym3(jjt, v)
    w = math.sqrt(max(det, 0.0))                                  # manipulability [m^3]
    w0 = params.manipulability_threshold
    if w < w0:
        y, _ = _solve_sym3(jjt + params.damping_max**2 * (1.0 - (w / w0) ** 2) * IDENTITY_3, v)
    qd: np.ndarray = jac.T @ y
    return qd


class DlsController(Controller):
    """See the module docstring. Limits from `spec` (default the iiwa 14)."""

    name = "dls"

    def __init__(self, params: DlsParams | None = None, spec: RobotSpec = IIWA14) -> None:
        super().__init__()
        self.params = DlsParams() if params is None else params
        self.spec = spec
        self.position_limit = JointPositionLimit(spec)
        self.speed_limit = JointSpeedLimit(spec)

    def compute(self, inp: ControlInput) -> ControlOutput:
        """qd [rad/s]: DLS, joints at their position dampers clamped, then speed-scaled."""
        jac = inp.ee_jacobian                                      # (3, 7)
        low_list, high_list = self.position_limit.velocity_bound_lists(inp.q_rad, inp.timestep_s)
        qd = dls_solve(jac, inp.v_des_world, self.params)
        if _within(qd, low_list, high_list):
            qd, scale = self.speed_limit.scale(qd)
            return ControlOutput(qd, speed_scale=scale)
        lower, upper = np.array(low_list), np.array(high_list)
        locked = np.zeros(self.spec.num_joints, dtype=bool)
        for _ in range(self.spec.num_joints):
            # Position limits: clamp the joints whose damper binds and re-solve the others.
            outside = ((qd < lower) | (qd > upper)) & ~locked
            if not outside.any():
                break
            locked |= outside
            qd_locked = np.where(locked, np.clip(qd, lower, upper), 0.0)
            residual = inp.v_des_world - jac @ qd_locked
            free_jac = jac * ~locked                               # locked columns zeroed
            qd = qd_locked + dls_solve(free_jac, residual, self.params)
        qd = np.clip(qd, lower, upper)
        qd, scale = self.speed_limit.scale(qd)
        return ControlOutput(qd, speed_scale=scale)


def _within(qd: np.ndarray, lower: list[float], upper: list[float]) -> bool:
    """Whether lower <= qd <= upper elementwise (NaN counts as within, as numpy's < does)."""
    return not any(v < lo or v > hi for v, lo, hi in zip(qd.tolist(), lower, upper))
