"""2- and 3-vectors as tuples of Python floats, for the per-step planner arithmetic.

A numpy call on a 3-vector costs ~0.5-1 us; the same arithmetic on floats ~10x less. The
elementwise operations here round exactly as numpy's do (the same operations in the same
order); the sums of products (`dot`, `mat_vec`, `mat_t_vec`) add in index order, whereas
numpy's BLAS may fuse multiply-adds, so those agree with numpy's to ~1 ulp, not bit for bit.
Units are the caller's: these are pure arithmetic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from operator import mul

FloatVec = tuple[float, ...]
"""A 2- or 3-vector of Python floats."""

PARALLEL_EPS = 1e-9
"""Below this length a vector is not normalised (`unit` returns it as it is)."""


def dot(a: Sequence[float], b: Sequence[float]) -> float:
    """a . b, summed in index order (unrolled for 3 and 2 components, any length else: the
    products summed by `sum` from 0, in the same order, without a generator's per-item cost)."""
    if len(a) == 3:
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    if len(a) == 2:
        return a[0] * b[0] + a[1] * b[1]
    total: float = sum(map(mul, a, b))
    return total


def norm(a: Sequence[float]) -> float:
    """|a| (the sum of squares in index order, as `dot(a, a)`)."""
    if len(a) == 3:
        return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return math.sqrt(a[0] * a[0] + a[1] * a[1])


def sub(a: Sequence[float], b: Sequence[float]) -> FloatVec:
    """a - b."""
    if len(a) == 3:
        return (a[0] - b[0], a[1] - b[1], a[2] - b[2])
    return (a[0] - b[0], a[1] - b[1])


def add(a: Sequence[float], b: Sequence[float]) -> FloatVec:
    """a + b."""
    if len(a) == 3:
        return (a[0] + b[0], a[1] + b[1], a[2] + b[2])
    return (a[0] + b[0], a[1] + b[1])


def scale(k: float, a: Sequence[float]) -> FloatVec:
    """k a."""
    if len(a) == 3:
        return (k * a[0], k * a[1], k * a[2])
    return (k * a[0], k * a[1])


def combine(ka: float, a: Sequence[float], kb: float, b: Sequence[float]) -> FloatVec:
    """ka a + kb b (numpy's `ka * a + kb * b`, rounded the same way)."""
    if len(a) == 3:
        return (ka * a[0] + kb * b[0], ka * a[1] + kb * b[1], ka * a[2] + kb * b[2])
    return (ka * a[0] + kb * b[0], ka * a[1] + kb * b[1])


def unit(a: Sequence[float]) -> tuple[FloatVec, float]:
    """a / |a| and |a|; a itself when |a| <= PARALLEL_EPS."""
    if len(a) == 3:
        a0, a1, a2 = a
        length = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        return ((a0 / length, a1 / length, a2 / length) if length > PARALLEL_EPS else (a0, a1, a2)), length
    a0, a1 = a
    length = math.sqrt(a0 * a0 + a1 * a1)
    return ((a0 / length, a1 / length) if length > PARALLEL_EPS else (a0, a1)), length


def mat_vec(rows: Sequence[Sequence[float]], v: Sequence[float]) -> FloatVec:
    """M v for a square M given by its rows."""
    if len(v) == 3:
        r0, r1, r2 = rows
        return (r0[0] * v[0] + r0[1] * v[1] + r0[2] * v[2],
                r1[0] * v[0] + r1[1] * v[1] + r1[2] * v[2],
                r2[0] * v[0] + r2[1] * v[1] + r2[2] * v[2])
    r0, r1 = rows
    return (r0[0] * v[0] + r0[1] * v[1], r1[0] * v[0] + r1[1] * v[1])


def mat_t_vec(rows: Sequence[Sequence[float]], v: Sequence[float]) -> FloatVec:
    """M^T v for a square M given by its rows."""
    if len(v) == 3:
        r0, r1, r2 = rows
        return (r0[0] * v[0] + r1[0] * v[1] + r2[0] * v[2],
                r0[1] * v[0] + r1[1] * v[1] + r2[1] * v[2],
                r0[2] * v[0] + r1[2] * v[1] + r2[2] * v[2])
    r0, r1 = rows
    return (r0[0] * v[0] + r1[0] * v[1], r0[1] * v[0] + r1[1] * v[1])


def scale_div(a: Sequence[float], k: float) -> FloatVec:
    """a / k (divided, as numpy's `a / k`: not multiplied by 1 / k)."""
    if len(a) == 3:
        return (a[0] / k, a[1] / k, a[2] / k)
    return (a[0] / k, a[1] / k)
