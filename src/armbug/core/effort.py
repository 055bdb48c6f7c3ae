"""The effort a trajectory costs: integrals over the recorded steps, sum of f_k dt_k.

Every integral is the sum of f_k * dt_k over the recorded steps, dt_k = t_{k+1} - t_k (the
last step has no interval and adds nothing). Derivatives are finite differences of the
record: qdd from qd (forward differences), the EE jerk from x (third differences), so a
trajectory of T steps gives T - 1 accelerations and T - 3 jerks.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def _intervals_s(t_s: FloatArray) -> FloatArray:
    """dt_k = t_{k+1} - t_k [s], shape (T - 1,)."""
    return np.diff(np.asarray(t_s, dtype=float))


def effort_torque(t_s: FloatArray, tau_n_m: FloatArray) -> float:
    """Integral of |tau|^2 dt [N^2 m^2 s]; tau (T, n) [N m] at the times t (T,) [s]."""
    dt = _intervals_s(t_s)
    return float(np.sum(np.sum(tau_n_m[:-1] ** 2, axis=1) * dt))


def effort_dynamic(t_s: FloatArray, tau_n_m: FloatArray, gravity_n_m: FloatArray) -> float:
    """Integral of |tau - g(q)|^2 dt [N^2 m^2 s]: what moving costs beyond holding the arm up;
    g (T, n) [N m] is the gravity torque at each recorded q."""
    return effort_torque(t_s, tau_n_m - gravity_n_m)


def energy(t_s: FloatArray, tau_n_m: FloatArray, qd_rad_s: FloatArray) -> float:
    """Integral of sum_i |tau_i qd_i| dt [J]: mechanical work, braking counted as spent."""
    dt = _intervals_s(t_s)
    return float(np.sum(np.sum(np.abs(tau_n_m[:-1] * qd_rad_s[:-1]), axis=1) * dt))


def effort_accel(t_s: FloatArray, qd_rad_s: FloatArray) -> float:
    """Integral of |qdd|^2 dt [rad^2/s^3], qdd from forward differences of qd (T, n) [rad/s]."""
    dt = _intervals_s(t_s)
    if dt.size == 0:
        return 0.0
    qdd = np.diff(qd_rad_s, axis=0) / dt[:, None]                  # (T - 1, n) [rad/s^2]
    return float(np.sum(np.sum(qdd**2, axis=1) * dt))


def jerk_ee(t_s: FloatArray, x_m: FloatArray) -> float:
    """Integral of |x'''|^2 dt [m^2/s^5] of the EE path x (T, d) [m], from third differences
    (uniform steps assumed, as every simulation here records; raises otherwise)."""
    dt = _intervals_s(t_s)
    if dt.size < 3:
        return 0.0
    step = float(dt[0])
    if not np.allclose(dt, step, rtol=1e-9, atol=0.0):
        raise ValueError("jerk_ee needs uniformly spaced samples")
    jerk = np.diff(x_m, n=3, axis=0) / step**3                       # (T - 3, d) [m/s^3]
    return float(np.sum(jerk**2) * step)


def max_torque_ratio(tau_n_m: FloatArray, limit_n_m: FloatArray) -> float:
    """Peak |tau_i| / limit_i over the record (NaN for an empty record)."""
    if tau_n_m.size == 0:
        return math.nan
    return float(np.max(np.abs(tau_n_m) / np.asarray(limit_n_m, dtype=float)))
