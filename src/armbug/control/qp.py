"""Whole-arm QP velocity controller (NEO / Faverjon-Tournassoud style), solved with qpsolvers.

Each step, over z = [qd (n), sigma (1)]:

    min  1/2 |J qd - v_des|^2 + 1/2 lambda |qd|^2 + 1/2 w sigma^2
    s.t. n_k^T J_k qd + sigma >= -xi (d_k - d_s) / (d_i - d_s) + n_k^T v_obs,k   for every
                                        link-obstacle pair k closer than d_i = d_s + margin
                                        (d_s = arm_clearance; ee_link_clearance for the EE link,
                                        whose EE point the planner keeps d_min away), and the
                                        same for the EE point itself with d_s = d_min - 3 mm
         lower <= qd <= upper           joint speed limits and position-limit dampers
         0 <= sigma <= sigma_max

d_k is the link's distance to the obstacle's surface, n_k the unit normal from the obstacle
to the link's closest point and J_k the linear Jacobian at that point, so n_k^T J_k qd is the
rate of change of d_k (velocity damper: the arm may approach at most at xi (d - d_s)/(d_i - d_s)
and never closer than d_s). The slack sigma keeps small violations (sensing noise, a link
already inside d_s) solvable; beyond sigma_max the QP is infeasible and the controller
commands a safe stop (qd = 0) and says why, it never raises.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..core import iiwa
from ..core.errors import InputError
from .base import ControlInput, Controller, ControlOutput
from .limits import SPEED_LIMIT_SAFETY, position_damper_bounds

ARM_CLEARANCE_M = 0.1
"""d_s: the distance every link keeps from every obstacle surface [m] (`--arm-clearance`)."""
EE_LINK_CLEARANCE_M = 0.02
"""d_s for the end-effector link itself [m]: the planner keeps the EE point d_min away, and
a larger d_s here would fight it whenever d_min < d_s + the flange's ~5 cm radius."""
INFLUENCE_MARGIN_M = 0.2
"""d_i = d_s + this [m]: pairs farther than d_i are not constrained."""
APPROACH_GAIN_M_S = 0.5
"""xi: the largest approach speed allowed at d_i [m/s]."""
REGULARISATION = 1e-3
"""lambda: joint-velocity regularisation, [m^2] per (rad)^2 ... small: the task leads."""
SLACK_WEIGHT = 1e4
"""w: the cost of using the clearance slack."""
SLACK_MAX_M_S = 0.05
"""sigma_max [m/s]: a larger violation than this makes the step infeasible (safe stop)."""
EE_INFLUENCE_M = 0.05
"""The EE point's own damper acts within d_min + this [m] ..."""
EE_HARD_MARGIN_M = 0.003
"""... and never lets it closer than d_min - this [m]: the planner holds d_min, the QP makes
sure that trading tracking for arm clearance cannot push the end effector inside."""
START_CLEARANCE_MARGIN_M = 0.01
"""The start configuration keeps arm_clearance + this [m] where the IK's null space allows."""
SOLVER = "daqp"
"""Any qpsolvers dense solver; daqp is the fastest here (~25 us for this size)."""


@dataclass(frozen=True)
class QpParams:
    arm_clearance: float = ARM_CLEARANCE_M
    ee_link_clearance: float = EE_LINK_CLEARANCE_M
    influence_margin: float = INFLUENCE_MARGIN_M
    ee_influence: float = EE_INFLUENCE_M
    ee_hard_margin: float = EE_HARD_MARGIN_M
    approach_gain: float = APPROACH_GAIN_M_S
    regularisation: float = REGULARISATION
    slack_weight: float = SLACK_WEIGHT
    slack_max: float = SLACK_MAX_M_S
    solver: str = SOLVER

    def __post_init__(self) -> None:
        for name in ("arm_clearance", "ee_link_clearance", "influence_margin", "ee_influence",
                     "ee_hard_margin", "approach_gain", "regularisation",
                     "slack_weight", "slack_max"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0.0:
                raise InputError(f"qp.{name}", f"must be a finite number >= 0, got {value!r}")
        if self.influence_margin <= 0.0:
            raise InputError("qp.influence_margin", "must be > 0")


class QpController(Controller):
    """See the module docstring."""

    name = "qp"
    needs_proximity = True

    def __init__(self, params: QpParams | None = None) -> None:
        import qpsolvers  # imported here: only the QP controller needs it (and scipy)

        self.params = QpParams() if params is None else params
        if self.params.solver not in qpsolvers.available_solvers:
            raise InputError("qp.solver", f"{self.params.solver!r} is not installed; available: "
                                          f"{qpsolvers.available_solvers}")
        self._solve_qp = qpsolvers.solve_qp
        self._solve_times_s: list[float] = []
        self.safe_stops = 0
        n = iiwa.NUM_JOINTS
        self._speed = iiwa.JOINT_SPEED_LIMIT_RAD_S * SPEED_LIMIT_SAFETY
        self._p_base = np.zeros((n + 1, n + 1))
        self._p_base[:n, :n] = self.params.regularisation * np.eye(n)
        self._p_base[n, n] = self.params.slack_weight

    @property
    def solve_times_s(self) -> list[float]:
        return self._solve_times_s

    def proximity_radius_m(self) -> float:
        p = self.params
        return max(p.arm_clearance, p.ee_link_clearance) + p.influence_margin

    def start_clearance_m(self) -> float | None:
        return self.params.arm_clearance + START_CLEARANCE_MARGIN_M

    def constraint_rows(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """G (m, n), h (m,) of the clearance constraints written G qd <= h (slack not included)."""
        p = self.params
        n = inp.q_rad.shape[0]
        blocks_g, blocks_h = [], []
        ee_link, d_s_arm, d_s_ee = iiwa.EE_LINK_INDEX, p.arm_clearance, p.ee_link_clearance
        pairs = [(prox, d_s_ee if prox.link_index == ee_link else d_s_arm) for prox in inp.proximities
                 if prox.link_index >= 0 and prox.distance_m < p.influence_margin + (
                     d_s_ee if prox.link_index == ee_link else d_s_arm)]    # base fixed; far pairs free
        if pairs:
            links = np.array([prox.link_index for prox, _ in pairs])
            distance = np.array([prox.distance_m for prox, _ in pairs])
            d_s = np.array([d for _, d in pairs])
            on_link = np.array([prox.point_on_link_world for prox, _ in pairs])   # (m, 3)
            normal = on_link - np.array([prox.point_on_obstacle_world for prox, _ in pairs])
            length = np.sqrt(np.sum(normal * normal, axis=1))
            keep = length > 1e-9                          # touching: no direction (sigma takes it)
            normal = normal[keep] / length[keep, None]
            jac = inp.point_jacobians(links[keep], on_link[keep])                    # (m, 3, n)
            v_obs = np.array([inp.obstacle_velocities[prox.obstacle_index] for prox, _ in pairs])[keep]
            blocks_g.append(-(normal[:, :, None] * jac).sum(axis=1))
            blocks_h.append(p.approach_gain * (distance[keep] - d_s[keep]) / p.influence_margin
                            - np.sum(normal * v_obs, axis=1))
        if inp.d_min is not None:                         # the EE point itself, d_min from each surface
            d_hard = inp.d_min - p.ee_hard_margin
            d_i_ee = inp.d_min + p.ee_influence
            for k, (distance_ee, normal_ee) in enumerate(inp.ee_clearances):
                if distance_ee < d_i_ee:
                    v_obs = inp.obstacle_velocities[k] if inp.obstacle_velocities else np.zeros(3)
                    blocks_g.append(-(normal_ee @ inp.ee_jacobian)[None])
                    blocks_h.append(np.array([p.approach_gain * (distance_ee - d_hard) / (d_i_ee - d_hard)
                                              - float(normal_ee @ v_obs)]))
        if not blocks_g:
            return np.zeros((0, n)), np.zeros(0)
        return np.vstack(blocks_g), np.concatenate(blocks_h)

    def compute(self, inp: ControlInput) -> ControlOutput:
        n = inp.q_rad.shape[0]
        jac = inp.ee_jacobian
        g_qd, h = self.constraint_rows(inp)
        lower, upper = position_damper_bounds(inp.q_rad, inp.timestep_s)
        lb = np.concatenate([np.maximum(lower, -self._speed), [0.0]])
        ub = np.concatenate([np.minimum(upper, self._speed), [self.params.slack_max]])
        p_mat = self._p_base.copy()
        p_mat[:n, :n] += jac.T @ jac
        q_vec = np.concatenate([-(jac.T @ inp.v_des_world), [0.0]])
        g_mat = h_vec = None
        if h.size:
            g_mat = np.hstack([g_qd, -np.ones((h.size, 1))])    # G qd - sigma <= h
            h_vec = h
        start = time.perf_counter()
        try:
            z = self._solve_qp(p_mat, q_vec, g_mat, h_vec, lb=lb, ub=ub, solver=self.params.solver)
        except Exception as exc:  # noqa: BLE001 - a solver failure is a safe stop, not a crash
            z, reason = None, f"QP solver error: {type(exc).__name__}: {exc}"
        else:
            reason = "QP infeasible: no joint velocity keeps every link clear"
        self._solve_times_s.append(time.perf_counter() - start)
        if z is None or not np.all(np.isfinite(z)):
            self.safe_stops += 1
            return ControlOutput(np.zeros(n), safe_stop=True, reason=reason)
        return ControlOutput(z[:n], slack=float(z[n]))
