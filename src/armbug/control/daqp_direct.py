"""daqp's C entry point `daqp_quadprog`, called through ctypes on preallocated structs: the same
solver, the same settings and the same arrays as `daqp.solve`, without its Python wrapper's
per-call work (argument parsing, memoryviews, result arrays, the `info` dict), which costs
several times daqp's own setup + solve at the QP controller's size (8 variables, a few rows).

The structs are those of daqp 0.11's C API (csrc/include/types.h and api.h of its source
distribution); `DaqpDirect.load()` returns None -- the caller keeps `daqp.solve` -- for any
other daqp version, when the library does not export the function, or when daqp's own default
settings, read back through these structs, differ from what its Python wrapper reports (a layout
that does not match). tests/test_qp.py checks the two paths give the same solution bit for bit.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
from typing import Any

import numpy as np

SUPPORTED_VERSIONS = ("0.11.0",)
"""daqp versions whose C structs are the ones below."""


class _Problem(ctypes.Structure):
    """DAQPProblem: min 1/2 x'Hx + f'x s.t. blower <= [x[:ms]; A x] <= bupper (row-major A)."""

    _fields_ = [("n", ctypes.c_int), ("m", ctypes.c_int), ("ms", ctypes.c_int),
                ("H", ctypes.c_void_p), ("f", ctypes.c_void_p), ("A", ctypes.c_void_p),
                ("bupper", ctypes.c_void_p), ("blower", ctypes.c_void_p), ("sense", ctypes.c_void_p),
                ("break_points", ctypes.c_void_p), ("nh", ctypes.c_int), ("problem_type", ctypes.c_int)]


class _Settings(ctypes.Structure):
    """DAQPSettings (filled by daqp's own `daqp_default_settings`)."""

    _fields_ = [("primal_tol", ctypes.c_double), ("dual_tol", ctypes.c_double), ("zero_tol", ctypes.c_double),
                ("pivot_tol", ctypes.c_double), ("progress_tol", ctypes.c_double),
                ("cycle_tol", ctypes.c_int), ("iter_limit", ctypes.c_int), ("fval_bound", ctypes.c_double),
                ("eps_prox", ctypes.c_double), ("eta_prox", ctypes.c_double), ("rho_soft", ctypes.c_double),
                ("rel_subopt", ctypes.c_double), ("abs_subopt", ctypes.c_double), ("sing_tol", ctypes.c_double),
                ("refactor_tol", ctypes.c_double), ("time_limit", ctypes.c_double), ("w_soft", ctypes.c_double),
                ("eq_reduction", ctypes.c_int), ("presolve", ctypes.c_int)]


class _Result(ctypes.Structure):
    """DAQPResult: daqp writes x and lam into the buffers given, and the scalars."""

    _fields_ = [("x", ctypes.c_void_p), ("lam", ctypes.c_void_p), ("fval", ctypes.c_double),
                ("soft_slack", ctypes.c_double), ("exitflag", ctypes.c_int), ("iter", ctypes.c_int),
                ("nodes", ctypes.c_int), ("solve_time", ctypes.c_double), ("setup_time", ctypes.c_double)]


def _wrapper_defaults(daqp: Any) -> dict[str, float]:
    """The default settings daqp's Python wrapper reports (a tiny model set up to read them)."""
    model = daqp.Model()
    model.setup(np.eye(1), np.zeros(1), np.zeros((0, 1)), np.ones(1), -np.ones(1))
    found: dict[str, float] = model.settings
    return found


class DaqpDirect:
    """One `daqp_quadprog` call per `solve` on the caller's arrays (their memory, as daqp.solve
    uses it: daqp keeps its working set in `sense`)."""

    def __init__(self, quadprog: Any, settings: _Settings) -> None:
        self._quadprog = quadprog
        self._settings = settings
        self._problem = _Problem()
        self._result = _Result()
        self._x = np.zeros(0)
        self._lam = np.zeros(0)
        self._arrays: tuple[np.ndarray, ...] = ()
        """The arrays the problem points at (referenced: their memory stays valid)."""
        self._args = (ctypes.byref(self._result), ctypes.byref(self._problem), ctypes.byref(self._settings))

    @classmethod
    def load(cls) -> DaqpDirect | None:
        """The direct path for the installed daqp, or None (use daqp.solve)."""
        try:
            import daqp  # type: ignore[import-not-found, unused-ignore]

            if importlib.metadata.version("daqp") not in SUPPORTED_VERSIONS:
                return None
            library = ctypes.CDLL(daqp.__file__)
            quadprog, defaults = library.daqp_quadprog, library.daqp_default_settings
        except (ImportError, OSError, AttributeError, importlib.metadata.PackageNotFoundError):
            return None
        quadprog.restype = None             # no argtypes: its one call passes the three prebuilt byrefs
        defaults.restype = None
        defaults.argtypes = (ctypes.POINTER(_Settings),)
        settings = _Settings()
        defaults(ctypes.byref(settings))
        reported = _wrapper_defaults(daqp)
        for name, *_ in _Settings._fields_:
            if name not in reported or getattr(settings, name) != reported[name]:
                return None
        return cls(quadprog, settings)

    def solve(self, h_mat: np.ndarray, f_vec: np.ndarray, a_mat: np.ndarray, upper: np.ndarray,
              lower: np.ndarray, sense: np.ndarray) -> tuple[np.ndarray, int] | None:
        """x (a fresh array) and daqp's exitflag for min 1/2 x'Hx + f'x s.t. lower <= [x; A x] <= upper
        (H (n, n), f (n,), A (k, n) row-major, upper, lower (n + k,) float64; sense (n + k,) intc),
        all C-contiguous, as daqp.solve(H, f, A, upper, lower, sense) takes them; None (nothing
        solved) for arrays of other types, layouts or sizes (daqp.solve's to handle)."""
        arrays = self._arrays
        if not (len(arrays) == 6 and h_mat is arrays[0] and f_vec is arrays[1] and a_mat is arrays[2]
                and upper is arrays[3] and lower is arrays[4] and sense is arrays[5]):
            if not self._set_problem((h_mat, f_vec, a_mat, upper, lower, sense)):
                return None
        self._quadprog(*self._args)
        return self._x.copy(), self._result.exitflag

    def _set_problem(self, arrays: tuple[np.ndarray, ...]) -> bool:
        """Point the problem at these arrays (kept referenced here, so that their memory stays
        theirs while the problem points at it); False when they do not fit daqp's structs."""
        h_mat, f_vec, a_mat, upper, lower, sense = arrays
        for array, dtype in zip(arrays, (np.float64,) * 5 + (np.intc,)):
            if array.dtype != dtype or not array.flags.c_contiguous:
                return False
        n, m, rows = f_vec.size, upper.size, a_mat.shape[0]
        if h_mat.shape != (n, n) or lower.size != m or sense.size != m or m - rows < 0 or a_mat.shape[1] != n:
            return False
        problem = self._problem
        problem.n, problem.m, problem.ms = n, m, m - rows
        problem.H, problem.f = h_mat.ctypes.data, f_vec.ctypes.data
        problem.A = a_mat.ctypes.data if rows else None
        problem.bupper, problem.blower, problem.sense = upper.ctypes.data, lower.ctypes.data, sense.ctypes.data
        problem.break_points, problem.nh, problem.problem_type = None, 0, 0
        if self._x.size != n:
            self._x = np.zeros(n)
        if self._lam.size < max(m, 1):
            self._lam = np.zeros(max(m, 1, 2 * self._lam.size))
        self._result.x, self._result.lam = self._x.ctypes.data, self._lam.ctypes.data
        self._arrays = arrays
        return True

    @property
    def last_times_s(self) -> float:
        """daqp's own setup + solve time [s] of the last call (its `info`'s)."""
        return float(self._result.setup_time + self._result.solve_time)

