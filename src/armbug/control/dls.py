"""Damped least squares (resolved-rate) velocity controller, the write-up's IK velocity control.

qd = J^T (J J^T + lambda^2 I)^-1 v, with lambda growing near singularities (Nakamura and
Hanafusa): lambda^2 = lambda_max^2 (1 - (w / w_0)^2) when the manipulability
w = sqrt(det(J J^T)) falls below w_0, else 0. Joints whose position-limit damper binds are
clamped and the rest re-solved for what remains of v; finally the whole vector is scaled
so that no joint exceeds its datasheet speed (direction kept).

Cost: J J^T and J^T y are one numpy call each (bit-identical to the numpy formulation: a
float loop would differ from BLAS's fused multiply-adds in the last bit, and costs the same);
the 3x3 solve, the position-damper test and the speed ratio run on floats in one pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core import floatvec as fv
from ..core.errors import InputError
from ..core.iiwa import IIWA14, RobotSpec
from .base import ControlInput, Controller, ControlOutput
from .constraints import JointPositionLimit, JointSpeedLimit
from .limits import POSITION_MARGIN_RAD

DAMPING_MAX_M = 0.05
"""lambda_max [m]."""
MANIPULABILITY_THRESHOLD_M3 = 0.005
"""w_0 [m^3]: damping starts below this manipulability (seed poses have w ~ 0.02 to 0.06)."""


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


Sym3 = tuple[float, float, float, float, float, float]
"""A symmetric 3x3 matrix as its upper triangle (a00, a01, a02, a11, a12, a22)."""


def _solve_sym3(a: Sym3, b: Sequence[float]) -> tuple[tuple[float, float, float], float]:
    """Solve the symmetric 3x3 system a y = b by cofactors; also return det(a).

    A closed form on floats: at 3x3, numpy's LAPACK call costs more than the arithmetic."""
    a00, a01, a02, a11, a12, a22 = a
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0.0:
        return (0.0, 0.0, 0.0), 0.0
    b0, b1, b2 = b
    return ((c00 * b0 + c01 * b1 + c02 * b2) / det,
            (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det), det


def _damped_coefficients(gram: Sym3, v: Sequence[float], params: DlsParams) -> tuple[float, float, float]:
    """y = (J J^T + lambda^2 I)^-1 v on floats, with lambda from the manipulability
    w = sqrt(det(J J^T)) [m^3]; gram = J J^T [m^2], v (3,) [m/s]."""
    y, det = _solve_sym3(gram, v)
    w = math.sqrt(max(det, 0.0))                                  # manipulability [m^3]
    w0 = params.manipulability_threshold
    if w < w0:
        lam_sq = params.damping_max**2 * (1.0 - (w / w0) ** 2)    # lambda^2 [m^2]
        a00, a01, a02, a11, a12, a22 = gram
        y, _ = _solve_sym3((a00 + lam_sq, a01, a02, a11 + lam_sq, a12, a22 + lam_sq), v)
    return y


def dls_solve(jac: np.ndarray, v: np.ndarray, params: DlsParams) -> np.ndarray:
    """qd = J^T (J J^T + lambda^2 I)^-1 v, shape (n,), with the manipulability-dependent lambda:
    the two products in numpy (one call each), the 3x3 solve on floats."""
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = jac.dot(jac.T).tolist()
    y = _damped_coefficients((a00, a01, a02, a11, a12, a22), v.tolist(), params)
    qd: np.ndarray = np.dot(y, jac)                 # y^T J = (J^T y)^T, one call (no array of y first)
    return qd


class DlsController(Controller):
    """See the module docstring. Limits from `spec` (default the iiwa 14)."""

    name = "dls"

    def __init__(self, params: DlsParams | None = None, spec: RobotSpec = IIWA14) -> None:
        super().__init__()
        self.params = DlsParams() if params is None else params
        self.spec = spec
        self.position_limit = JointPositionLimit(spec, margin_rad=POSITION_MARGIN_RAD)
        self.speed_limit = JointSpeedLimit(spec)
        # Per joint: the damper's low and high position [rad] (the margin inside the limits) and
        # the datasheet speed [rad/s], as floats for the per-step test.
        self._joint_bounds: list[tuple[float, float, float]] = list(zip(
            (spec.joint_lower_rad + POSITION_MARGIN_RAD).tolist(),
            (spec.joint_upper_rad - POSITION_MARGIN_RAD).tolist(), spec.joint_speed_limit_rad_s.tolist()))

    def compute(self, inp: ControlInput) -> ControlOutput:
        """qd [rad/s]: DLS, joints at their position dampers clamped, then speed-scaled."""
        qd = dls_solve(inp.ee_jacobian, inp.v_des_world, self.params)
        ratio = self._speed_ratio_within_dampers(qd.tolist(), inp.q_rad.tolist(), inp.timestep_s)
        if ratio is None:
            return self._clamped(inp, qd)
        if ratio <= 1.0:
            return ControlOutput(qd, speed_scale=1.0)
        return ControlOutput(qd / ratio, speed_scale=1.0 / ratio)

    def _clamped(self, inp: ControlInput, qd: np.ndarray) -> ControlOutput:
        """qd [rad/s] with the joints whose position damper binds clamped and the others
        re-solved for what remains of v, then speed-scaled. On floats: at n = 7 the loop's
        dozen numpy calls per round cost more than the arithmetic (this path runs whenever a
        damper binds, a third of the potential field's steps). The sums run over the locked
        joints (residual) or the free ones (Gram matrix, re-solve) only: the array algorithm's
        zeroed columns add exact zeros, so the result is the same."""
        low, high = self.position_limit.velocity_bound_lists(inp.q_rad, inp.timestep_s)
        jac_rows = inp.ee_jacobian.tolist()                        # 3 rows of n [m/rad]
        v = inp.v_des_world.tolist()
        q = qd.tolist()
        free = list(range(len(q)))
        locked: list[int] = []
        for _ in range(len(q)):
            # Position limits: clamp the joints whose damper binds and re-solve the others.
            outside = [i for i in free if q[i] < low[i] or q[i] > high[i]]
            if not outside:
                break
            for i in outside:
                q[i] = min(max(q[i], low[i]), high[i])
            locked = sorted(locked + outside)
            free = [i for i in free if i not in outside]
            residual = [vr - fv.dot([row[i] for i in locked], [q[i] for i in locked])
                        for vr, row in zip(v, jac_rows)]
            f0, f1, f2 = ([row[i] for i in free] for row in jac_rows)    # the free columns
            gram = (fv.dot(f0, f0), fv.dot(f0, f1), fv.dot(f0, f2),
                    fv.dot(f1, f1), fv.dot(f1, f2), fv.dot(f2, f2))
            y0, y1, y2 = _damped_coefficients(gram, residual, self.params)
            for i, a0, a1, a2 in zip(free, f0, f1, f2):
                q[i] = a0 * y0 + a1 * y1 + a2 * y2
        clipped = np.array([min(max(qi, lo), hi) for qi, lo, hi in zip(q, low, high)])
        qd_out, scale = self.speed_limit.scale(clipped)
        return ControlOutput(qd_out, speed_scale=scale)

    def _speed_ratio_within_dampers(self, qd: list[float], q: list[float], timestep_s: float) -> float | None:
        """max_i |qd_i| / (safety x limit_i) -- the factor JointSpeedLimit.scale divides by --
        when qd [rad/s] lies within every joint's position-damper bounds at q [rad] (the same
        arithmetic as JointPositionLimit.velocity_bound_lists, on floats); None when one binds."""
        rate = min(self.position_limit.gain_1_s, 1.0 / timestep_s)
        ratio = 0.0
        for v, qi, (low, high, limit) in zip(qd, q, self._joint_bounds):
            # v < min(-rate (q - low), 0) is v < 0 and v < -rate (q - low); likewise above.
            if v < 0.0:
                if v < -rate * (qi - low):
                    return None
                v_ratio = -v / limit
            elif v > 0.0:
                if v > rate * (high - qi):
                    return None
                v_ratio = v / limit
            else:
                continue
            if v_ratio > ratio:
                ratio = v_ratio
        return ratio / self.speed_limit.safety
