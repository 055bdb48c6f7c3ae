"""A control-barrier filter for the planner's point in the plane: no command carries it into any
obstacle's d_min region, whichever obstacle the planner is busy with.

For obstacle j at surface distance d_j [m] with outward unit normal n_j, the barrier is
h_j = d_j - d_min [m] (d_min: the planner's, which may carry a margin for a robot that lags its
command), and the command v [m/s] must satisfy the barrier condition (Ames et al., "Control barrier
functions: theory and applications", ECC 2019)

    n_j . v >= -rate h_j          (rate [1/s]),

so h_j decays at most exponentially towards 0 and a point inside (h_j < 0) is pushed out at
rate |h_j|. The filtered command is the one nearest to the planner's:

    min |v - v_des|^2 + w s^2   s.t.  n_j . v + s >= -rate h_j  (j near),   s >= 0,

solved by daqp (the slack s, weight w, keeps it feasible where two regions' normals oppose:
a gap narrower than 2 d_min, never the case between separate obstacles). When v_des already
satisfies every row -- all the time away from obstacles, and on the followed boundary, where
boundary following's radial term is this barrier with rate = its radial gain -- it is returned
as it is and no QP is solved.

Why it is needed: boundary following leaves one obstacle and heads along the tangent to the
next from wherever it is (the look-ahead approach); that direction is chosen for the next
obstacle only, and a wheeled robot that followed the first one a few millimetres inside its
d_min (its tracking error round a curve) then cut straight through the first one's region:
the dynamic Husky's controlled point dipped 8 cm inside d_min on field-2d.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.floatvec import FloatVec

SLACK_WEIGHT = 1.0e4
"""w: the cost of one m/s of barrier slack against one m/s of deviation from v_des (squared); a
row the command could meet is broken by at most ~1e-4 x the deviation meeting it costs [m/s]."""
VIOLATION_TOLERANCE_M_S = 1e-9
"""A row met to within this [m/s] counts as met (the followed boundary's row is met exactly)."""
NO_BOUND = 1e30
"""daqp's 'no bound'."""


def _daqp() -> Any:
    import daqp  # type: ignore[import-not-found, unused-ignore]  # a core dependency; loaded on first use

    return daqp


def barrier_filter(v_des: FloatVec, clearances: Sequence[tuple[float, FloatVec]], d_min: float,
                   rate_1_s: float) -> FloatVec:
    """The command nearest to v_des [m/s] (2,) that meets every obstacle's barrier row (module
    docstring); `clearances`: each obstacle's (surface distance [m], outward unit normal) at the
    point. Rows of obstacles far enough away that v_des cannot break them are left out."""
    every = [(n, -rate_1_s * (d - d_min)) for d, n in clearances]      # n . v >= bound
    violated = any(n[0] * v_des[0] + n[1] * v_des[1] < bound - VIOLATION_TOLERANCE_M_S for n, bound in every)
    if not violated:
        return v_des
    # the filtered command differs from v_des by at most its speed plus the largest push out, so a
    # row whose bound lies below minus twice that cannot bind: left out of the QP
    reach = 2.0 * (math.hypot(v_des[0], v_des[1]) + max(0.0, max(bound for _, bound in every)))
    rows = [(n, bound) for n, bound in every if bound >= -reach]
    m = len(rows)
    hessian = np.diag([1.0, 1.0, SLACK_WEIGHT])
    linear = np.array([-v_des[0], -v_des[1], 0.0])
    a = np.array([[n[0], n[1], 1.0] for n, _ in rows])
    upper = np.concatenate([[NO_BOUND, NO_BOUND, NO_BOUND], np.full(m, NO_BOUND)])
    lower = np.concatenate([[-NO_BOUND, -NO_BOUND, 0.0], [bound for _, bound in rows]])
    sense = np.zeros(3 + m, dtype=np.intc)
    z, _, exitflag, _ = _daqp().solve(hessian, linear, a, upper, lower, sense)
    if exitflag <= 0 or not all(math.isfinite(float(c)) for c in z):
        raise RuntimeError(f"the planar barrier QP failed (daqp exit flag {exitflag})")
    return (float(z[0]), float(z[1]))
