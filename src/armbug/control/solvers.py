"""Dense QP solvers for the controllers: daqp called directly on a preallocated workspace, any
other qpsolvers solver through qpsolvers.solve_qp (the documented fallback).

Both solve  min 1/2 z^T P z + q^T z  s.t.  G z[:n] - z[n] <= h,  lb <= z <= ub, where z = [qd
(n) [rad/s], sigma (1) [m/s]]: the slack sigma relaxes every row alike. The caller writes G,
h, lb and ub straight into a `QpWorkspace` (daqp's layout: no copies per step).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..core.errors import InputError
from ..core.float_buffer import FloatBuffer
from .daqp_direct import DaqpDirect

INITIAL_ROWS = 32
"""General rows preallocated by a workspace; it doubles when a step needs more."""
INFINITE_BOUND = 1e30
"""daqp's 'no bound' [same unit as the bound]."""
INFEASIBLE = "QP infeasible: no joint velocity keeps every link clear"


class QpWorkspace:
    """daqp's arrays for num_vars = n + 1 variables (qd, then sigma) and up to `capacity` rows:
    a (capacity, n + 1) = [G, -1]; upper (n + 1 + capacity,) = [ub, h]; lower = [lb, -inf].
    The views `lb`, `ub` (n + 1,) (`lb_qd`, `ub_qd` (n,) without the slack's), `g(m)` (m, n)
    and `h(m)` (m,) are where the caller writes. lower and upper are the two rows of one
    array, so that `bounds_qd` (2, n) = [lb_qd; ub_qd] is filled by one operation."""

    def __init__(self, num_vars: int, capacity: int = INITIAL_ROWS) -> None:
        self.num_vars = num_vars
        self._allocate(capacity)

    def _allocate(self, capacity: int) -> None:
        n = self.num_vars
        self.a = np.zeros((capacity, n))
        self.a[:, n - 1] = -1.0                                    # the slack column
        self._bounds = np.zeros((2, n + capacity))                 # [lower; upper], each contiguous
        self.lower, self.upper = self._bounds[0], self._bounds[1]
        self.lower.fill(-INFINITE_BOUND)
        self.sense = np.zeros(n + capacity, dtype=np.intc)
        self.lb, self.ub = self.lower[:n], self.upper[:n]
        self.lb_qd, self.ub_qd = self.lower[:n - 1], self.upper[:n - 1]     # without the slack's
        self.bounds_qd = self._bounds[:, :n - 1]
        """[lb_qd; ub_qd] (2, n) [rad/s] (a view)."""
        self._bounds_buffer = FloatBuffer(self._bounds)
        self._h_start = n + capacity + n
        """Where h (the upper bounds past the variables') starts in `_bounds`' flat memory."""
        self._views: dict[int, WorkspaceViews] = {}

    def reserve(self, m: int) -> None:
        """Make room for m rows (grows by doubling). Call it before writing a step's rows and
        bounds: growing does not keep them."""
        if m > self.a.shape[0]:
            self._allocate(max(m, 2 * self.a.shape[0]))

    def views(self, m: int) -> WorkspaceViews:
        """The views of the first m rows (made once per m): G block (m, n), h (m,) [m/s], and
        daqp's a (m, n + 1), upper, lower, sense (n + 1 + m,)."""
        found = self._views.get(m)
        if found is None:
            n, end = self.num_vars, self.num_vars + m
            found = WorkspaceViews(self.a[:m, :n - 1], self.upper[n:end], self.a[:m], self.upper[:end],
                                   self.lower[:end], self.sense[:end])
            self._views[m] = found
        return found

    def write_bounds(self, lb: Sequence[float], ub: Sequence[float]) -> None:
        """lb[:k], ub[:k] = lb, ub (k <= n + 1 floats each, one call each)."""
        self._bounds_buffer.write(0, lb)
        self._bounds_buffer.write(self._h_start - self.num_vars, ub)

    def write_h(self, start: int, values: Sequence[float]) -> None:
        """h[start:start + len(values)] = values [m/s] (floats, one call; rows within `reserve`'s)."""
        self._bounds_buffer.write(self._h_start + start, values)

    def g(self, m: int) -> np.ndarray:
        """The first m rows' G block (m, n) (view; the slack column is fixed at -1)."""
        return self.views(m).g

    def h(self, m: int) -> np.ndarray:
        """The first m rows' right-hand sides (m,) [m/s] (view)."""
        return self.views(m).h


class WorkspaceViews(NamedTuple):
    """Views of a QpWorkspace's first m rows (see QpWorkspace.views)."""

    g: np.ndarray
    h: np.ndarray
    a: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    sense: np.ndarray


class QpSolver(ABC):
    """One dense QP solve per step (see the module docstring)."""

    @abstractmethod
    def solve(self, p_mat: np.ndarray, q_vec: np.ndarray, workspace: QpWorkspace,
              m: int) -> tuple[np.ndarray | None, str]:
        """z (n + 1,) or None with the reason: P (n+1, n+1), q (n+1,), and the first m rows
        and the bounds of `workspace`."""


class DaqpSolver(QpSolver):
    """daqp on the workspace's arrays as they are: its C entry point directly (daqp_direct) where
    the installed daqp's structs are known, else daqp.solve (the same solver and settings)."""

    def __init__(self) -> None:
        import daqp  # type: ignore[import-not-found, unused-ignore]  # only the QP needs it

        self._daqp: Any = daqp
        self._direct = DaqpDirect.load()

    def solve(self, p_mat: np.ndarray, q_vec: np.ndarray, workspace: QpWorkspace,
              m: int) -> tuple[np.ndarray | None, str]:
        views = workspace.views(m)
        try:
            found = None if self._direct is None else self._direct.solve(p_mat, q_vec, *views[2:])
            if found is not None:
                z, exitflag = found
            else:
                z, _, exitflag, _ = self._daqp.solve(p_mat, q_vec, views.a, views.upper, views.lower, views.sense)
        except Exception as exc:  # noqa: BLE001 - a solver failure is a safe stop, not a crash
            return None, f"QP solver error: {type(exc).__name__}: {exc}"
        if exitflag <= 0 or not math.isfinite(sum(z.tolist())):     # any inf or nan: not finite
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

    def solve(self, p_mat: np.ndarray, q_vec: np.ndarray, workspace: QpWorkspace,
              m: int) -> tuple[np.ndarray | None, str]:
        g_mat = h_vec = None
        if m:
            g_mat, h_vec = workspace.a[:m].copy(), workspace.h(m).copy()     # G qd - sigma <= h
        try:
            z = self._solve_qp(p_mat, q_vec, g_mat, h_vec, lb=workspace.lb.copy(), ub=workspace.ub.copy(),
                               solver=self.name)
        except Exception as exc:  # noqa: BLE001 - a solver failure is a safe stop, not a crash
            return None, f"QP solver error: {type(exc).__name__}: {exc}"
        if z is None or not np.all(np.isfinite(z)):
            return None, INFEASIBLE
        return np.asarray(z), ""


def make_qp_solver(name: str) -> QpSolver:
    """daqp (direct) for "daqp", else the qpsolvers fallback; InputError if not installed."""
    if name == "daqp":
        try:
            return DaqpSolver()
        except ImportError as exc:
            raise InputError("qp.solver", "daqp is not installed; pip install daqp, or pick "
                                          "another qpsolvers solver") from exc
    return QpsolversSolver(name)
