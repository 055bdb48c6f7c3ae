"""The QP's evading step: two slacks, so a moving obstacle's rows may give way and the static ones not.

When a step's clearance rows admit no joint velocity within the slack and a moving obstacle is
in them (no outrun: `qp.outrun_rows`), holding still would let the obstacle come on. The
evading step solves the same cost over z = [qd (n), sigma_static, sigma_moving]:

    G_k qd - sigma_static <= h_k     rows of static obstacles (n^T v_obs = 0): sigma_static <= sigma_max
    G_k qd - sigma_moving <= h_k     rows of moving obstacles (n^T v_obs != 0): sigma_moving <= evade max

Only the moving obstacles' dampers are relaxed (the least violation the slack weight finds);
the static rows keep the ordinary slack bound, so evading a hand never pushes a link into a
shelf. If even that is infeasible (the static rows themselves are wedged) the caller stops.
"""

from __future__ import annotations

import numpy as np

from .solvers import QpSolver, QpWorkspace


class EvadingQp:
    """One evading solve for n joints (see the module docstring): its own workspace of n + 2
    variables, filled from the ordinary step's cost, rows and bounds."""

    def __init__(self, num_joints: int, solver: QpSolver, slack_weight: float,
                 moving_slack_weight: float | None = None) -> None:
        self._n = n = num_joints
        self._solver = solver
        self._workspace = QpWorkspace(n + 2)
        self._p_mat = np.zeros((n + 2, n + 2))                     # (n + 2, n + 2)
        self._p_mat[n, n] = slack_weight
        self._p_mat[n + 1, n + 1] = slack_weight if moving_slack_weight is None else moving_slack_weight
        self._q_vec = np.zeros(n + 2)                              # (n + 2,)
        self.static_slack_m_s = 0.0
        """The last feasible solve's sigma_static [m/s]."""

    def solve(self, p_qd: np.ndarray, q_qd: np.ndarray, g: np.ndarray, h_m_s: np.ndarray,
              moving: np.ndarray, lower_rad_s: np.ndarray, upper_rad_s: np.ndarray,
              static_slack_max_m_s: float, moving_slack_max_m_s: float) -> tuple[np.ndarray | None, float]:
        """qd (n,) [rad/s] and the moving rows' slack [m/s], or (None, 0) when infeasible: cost
        1/2 qd^T P qd + q^T qd (P (n, n), q (n,)) plus the slacks' weight, rows g qd <= h (g (m, n),
        h (m,) [m/s]) whose `moving` (m,) bool ones relax by up to moving_slack_max and the rest
        by up to static_slack_max [m/s], joint box [lower, upper] (n,) [rad/s]."""
        n, m, ws = self._n, int(h_m_s.size), self._workspace
        ws.reserve(m)
        self._p_mat[:n, :n] = p_qd
        self._q_vec[:n] = q_qd
        views = ws.views(m)
        views.a[:, :n] = g
        views.a[:, n] = np.where(moving, 0.0, -1.0)               # sigma_static's column
        views.a[:, n + 1] = np.where(moving, -1.0, 0.0)           # sigma_moving's column
        views.upper[n + 2:] = h_m_s
        ws.lb[:n], ws.ub[:n] = lower_rad_s, upper_rad_s
        ws.lb[n:], ws.ub[n], ws.ub[n + 1] = 0.0, static_slack_max_m_s, moving_slack_max_m_s
        z, _ = self._solver.solve(self._p_mat, self._q_vec, ws, m)
        if z is None:
            return None, 0.0
        self.static_slack_m_s = float(z[n])
        return z[:n], float(z[n + 1])
