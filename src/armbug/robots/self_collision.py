"""Self-clearance of an arm on PyBullet's meshes: how near its non-adjacent links came
(`min_self_clearance_m`, result.json's `min_self_clearance`) and whether two touch (`touching_pair`).

PyBullet's mesh query between two links of one body costs ~20-70 us a pair, so the
conservative capsule model (never farther apart than the meshes; robots.link_capsules) screens
first, every SELF_SAMPLE_STRIDE recorded steps: only a pair whose capsules come within
SELF_MESH_BELOW_M is asked on the meshes, at the sampled step where its capsules came nearest
and SELF_REFINE_STEPS either side; any other pair counts by its capsules' smallest distance (never
more than its meshes'). The metric is therefore a sampled value and, away from contact, a lower bound.
"""

from __future__ import annotations

import numpy as np

from .iiwa import ArmSimulation

SELF_QUERY_M = 0.1
"""Pairs farther apart than this [m] count as clear: the metric is at most this."""
SELF_SAMPLE_STRIDE = 8
"""The capsules are checked every this many recorded steps (240 Hz / 8: 30 Hz)."""
SELF_REFINE_STEPS = 2
"""Around each pair's nearest sampled step, every step this far either side is asked on the meshes."""
SELF_CANDIDATES = 1
"""The sampled steps per pair, nearest capsules first, whose neighbourhoods are asked on the meshes."""
SELF_MESH_BELOW_M = 0.03
"""Only a pair whose capsules came within this [m] is asked on the meshes; the others' smallest
capsule distance (a lower bound of the meshes') stands for them."""


def mesh_pair_distance_m(sim: ArmSimulation, a: int, b: int, within_m: float = SELF_QUERY_M) -> float:
    """PyBullet's mesh distance [m] between links a and b at the arm's current q (`within_m` when
    farther)."""
    found = sim.pair_closest_points(a, b, within_m)
    return min([within_m, *[c[8] for c in found]])


def min_self_clearance_m(sim: ArmSimulation, q_rows_rad: np.ndarray) -> float:
    """The smallest mesh distance [m] between non-adjacent links over the recorded configurations
    (T, n) (see the module docstring), at most SELF_QUERY_M; leaves the arm at the last row."""
    if q_rows_rad.shape[0] == 0 or not sim.spec.self_row_pairs:
        return SELF_QUERY_M
    nearest: dict[tuple[int, int], list[tuple[float, int]]] = {}
    samples = list(range(0, q_rows_rad.shape[0], SELF_SAMPLE_STRIDE))
    if samples[-1] != q_rows_rad.shape[0] - 1:
        samples.append(q_rows_rad.shape[0] - 1)
    for k in samples:
        sim.reset(q_rows_rad[k])
        for a, b, d, *_ in sim.capsule_self_rows(SELF_QUERY_M):
            nearest.setdefault((int(a), int(b)), []).append((d, k))
    best = SELF_QUERY_M
    last = q_rows_rad.shape[0] - 1
    for (a, b), seen in nearest.items():
        closest = min(seen)[0]
        if closest >= SELF_MESH_BELOW_M:
            best = min(best, closest)
            continue
        steps: set[int] = set()
        for _, k in sorted(seen)[:SELF_CANDIDATES]:
            steps.update(range(max(0, k - SELF_REFINE_STEPS), min(last, k + SELF_REFINE_STEPS) + 1))
        for k in sorted(steps):
            sim.reset(q_rows_rad[k])
            best = min(best, mesh_pair_distance_m(sim, a, b))
    sim.reset(q_rows_rad[last])
    return best


def touching_pair(sim: ArmSimulation, q_rad: np.ndarray) -> tuple[int, int, float] | None:
    """The first non-adjacent link pair (a, b, mesh distance [m]) that touches (distance <= 0) at
    q [rad], or None; the arm is left at q. Every pair on the meshes (a few ms once per trial; the
    capsule model is not built here: its backend is the controller's choice, made later)."""
    sim.reset(q_rad)
    for a, b in sim.spec.self_link_pairs:
        distance = mesh_pair_distance_m(sim, a, b, TOUCH_QUERY_M)
        if distance <= 0.0:
            return a, b, distance
    return None


TOUCH_QUERY_M = 1e-3
"""The touch test's query radius [m] (PyBullet culls pairs farther apart cheaply)."""
