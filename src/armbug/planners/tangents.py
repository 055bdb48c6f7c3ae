"""The boundary-following planner's tangent rule on floats (no cross product, 2-D and 3-D):
the projection of a reference direction onto a normal's tangent space, and a normal turned by
+90 deg in the following plane (see boundary_following's module docstring)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core import floatvec as fv
from ..core.floatvec import FloatVec


def tangent_projection_floats(r: Sequence[float], n: Sequence[float]) -> tuple[FloatVec, float]:
    """Unit projection of the reference direction r onto the tangent space of the unit normal
    n, r - (r . n) n, and the projection's length (|r| sin(angle(r, n))); floats."""
    return fv.unit(fv.combine(1.0, r, -fv.dot(r, n), n))


def rotate_in_plane_floats(n: Sequence[float], e1: Sequence[float],
                           e2: Sequence[float]) -> tuple[FloatVec, float]:
    """n turned by +90 deg in the oriented plane of the orthonormal pair (e1, e2) -- the unit
    tangent (n . e1) e2 - (n . e2) e1 -- and the length of n's in-plane part (2-D or 3-D); floats."""
    return fv.unit(fv.combine(fv.dot(n, e1), e2, -fv.dot(n, e2), e1))


def tangent_projection(r: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, float]:
    """`tangent_projection_floats` on arrays (dim,)."""
    t, norm = tangent_projection_floats(r.tolist(), n.tolist())
    return np.array(t), norm

