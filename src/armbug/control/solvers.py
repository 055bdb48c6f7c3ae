"""Dense QP solvers for the controllers: daqp called directly with preallocated arrays, any
other qpsolvers solver through qpsolvers.solve_qp (the documented fallback).

Both solve  min 1/2 z^T P z + q^T z  s.t.  G z[:n] - z[n] <= h,  lb <= z <= ub, where z = [qd
(n) [rad/s], sigma (1) [m/s]]: the slack sigma relaxes every row alike.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from ..core.errors import InputError

INITIAL_ROWS = 32
"""General rows preallocated by the daqp solver; it doubles when a step needs more."""
INFINITE_BOUND = 1e30
"""daqp's 'no bound' [same unit as the bound]."""
INFEASIBLE = "QP infeasible: no joint velocity keeps every link clear"


class QpSolver(ABC):
    """One dense QP solve per step (see the module docstring)."""

    @abstractmethod
    def solve(self, p_mat: np.ndarray, q_vec: np.ndarray, g_qd: np.ndarray, h: np.ndarray,
              lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray | None, str]:
        """z (n + 1,) or None with the reason: P (n+1, n+1), q (n+1,), G (m, n), h (m,),
        lb, ub (n+1,)."""


class DaqpSolver(QpSolver):
    """daqp.solve on preallocated A = [G, -1], bupper = [ub, h], blower = [lb, -inf]."""

    def __init__(self, num_vars: int) -> None:
        import daqp  # type: ignore[import-not-found, unused-ignore]  # only the QP needs it

        self._daqp: Any = daqp
        self._n = num_vars
        self._allocate(INITIAL_ROWS)

    def _allocate(self, rows: int) -> None:
        n = self._n
        self._a = np.zeros((rows, n))
        self._a[:, n - 1] = -1.0                                   # the slack column
        self._bu = np.zeros(n + rows)
        self._bl = np.full(n + rows, -INFINITE_BOUND)
        self._sense = np.zeros(n + rows, dtype=np.intc)

    def solve(self, p_mat: np.ndarray, q_vec: np.ndarray, g_qd: np.ndarray, h: np.ndarray,
              lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray | None, str]:
        n, m = self._n, h.size
        if m > self._a.shape[0]:
            self._allocate(max(m, 2 * self._a.shape[0]))
        a = self._a[:m]
        a[:, :n - 1] = g_qd
        bu, bl = self._bu[:n + m], self._bl[:n + m]
        bu[:n], bl[:n] = ub, lb
        bu[n:] = h
        try:
            z, _, exitflag, _ = self._daqp.solve(p_mat, q_vec, a, bu, bl, self._sense[:n + m])
        except Exception as exc:  # noqa: BLE001 - a solver failure is a safe stop, not a crash
            return None, f"QP solver error: {type(exc).__name__}: {exc}"
        if exitflag <= 0 or not math.isfinite(float(z @ z)):
            return None, INFEASIBLE
        return z, ""


class QpsolversSolver(QpSolver):
    """qpsolvers.solve_qp with the named solver (slower: it rebuilds and checks every call)."""

    def __init__(self, name: str) -> None:
        import qpsolvers  # imported here: only this fallback needs it (and scipy)

        if name not in qpsolvers.available_solvers:
            raise InputError("qp.solver", f"{name!r} is not installed; available: "
                                          f"{qpsolvers.available_solvers}")
        self.name = name
        self._solve_qp: Any = qpsolvers.solve_qp

    def solve(self, p_mat: np.ndarray, q_vec: np.ndarray, g_qd: np.ndarray, h: np.ndarray,
              lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray | None, str]:
        g_mat = h_vec = None
        if h.size:
            g_mat = np.hstack([g_qd, -np.ones((h.size, 1))])       # G qd - sigma <= h
            h_vec = h
        try:
            z = self._solve_qp(p_mat, q_vec, g_mat, h_vec, lb=lb, ub=ub, solver=self.name)
        except Exception as exc:  # noqa: BLE001 - a solver failure is a safe stop, not a crash
            return None, f"QP solver error: {type(exc).__name__}: {exc}"
        if z is None or not np.all(np.isfinite(z)):
            return None, INFEASIBLE
        return np.asarray(z), ""


def make_qp_solver(name: str, num_vars: int = 8) -> QpSolver:
    """daqp (direct) for "daqp", else the qpsolvers fallback; InputError if not installed."""
    if name == "daqp":
        try:
            return DaqpSolver(num_vars)
        except ImportError as exc:
            raise InputError("qp.solver", "daqp is not installed; pip install daqp, or pick "
                                          "another qpsolvers solver") from exc
    return QpsolversSolver(name)
