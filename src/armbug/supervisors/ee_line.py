"""Task-space candidates: the EE along a straight line (or one via point) to the goal, by differential IK.

Before any joint-space search the fallback tries to move the end effector as a person would:
straight from where it stalled to the goal, or -- the line blocked -- through one via point
beside it (VIA_OFFSETS_M off the line's middle, VIA_DIRECTIONS round it), shortest candidate
first. A candidate whose EE polyline comes within d_min of an obstacle is dropped at once (the
obstacles' exact distances, no arm check). Otherwise the arm follows the polyline in
STEP_M steps of damped least squares (position only, DAMPING_M), its null space drawn
NULL_GAIN per step towards the clear target configuration, every state checked by the
planner's validity (every RESOLUTION of joint motion, as OMPL checks a motion; a step's states
in one batch when the validity has `first_invalid`); the first invalid state ends the
candidate. A path has EE path / straight of its polyline's: 1 when the line is clear.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from ..core.obstacles import Obstacle

STEP_M = 0.02
"""EE step [m] along a candidate polyline."""
DAMPING_M = 0.01
"""Damping of the least-squares step [m]."""
NULL_GAIN = 0.08
"""Fraction of the joint error to the clear target configuration taken in the null space per step."""
FINAL_TOLERANCE_M = 0.002
"""A candidate reaches the goal when the EE is this near it [m]."""
FINAL_ITERATIONS = 10
"""Correction steps at the goal before a candidate is given up."""
LIMIT_PASSES = 3
"""Re-solves of a step with the joints it would push through a position limit held."""
VIA_OFFSETS_M = (0.1, 0.2, 0.3)
"""How far [m] a via point lies off the straight line's middle ..."""
VIA_DIRECTIONS = 8
"""... in this many directions evenly round it."""
EE_LINE_MARGIN_M = 0.005
"""A candidate's EE polyline keeps d_min plus this [m] from every obstacle (else dropped)."""

Valid = Callable[[np.ndarray], bool]
"""A configuration's validity (the planner's checker)."""
Kinematics = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""q [rad] (n,) -> the EE point (3,) [m] and its linear Jacobian (3, n) [m/rad]."""


def candidate_polylines(start_world: np.ndarray, goal_world: np.ndarray, obstacles: Sequence[Obstacle],
                        d_min_m: float) -> list[np.ndarray]:
    """The EE polylines (k, 3) [m] to try, shortest first: the straight line, then via points;
    only those whose every segment keeps d_min + EE_LINE_MARGIN_M from every obstacle."""
    return list(iter_candidate_polylines(start_world, goal_world, obstacles, d_min_m))


def iter_candidate_polylines(start_world: np.ndarray, goal_world: np.ndarray, obstacles: Sequence[Obstacle],
                             d_min_m: float) -> Iterator[np.ndarray]:
    """`candidate_polylines` one at a time (the same polylines, the same order): a candidate's
    obstacle clearances are computed only when the one before it has been tried (a stage that
    spends its checks on the first candidates never pays for the rest)."""
    line = goal_world - start_world
    length = float(np.linalg.norm(line))
    if length < 1e-9:
        return
    axis = line / length
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    middle = 0.5 * (start_world + goal_world)
    candidates = [np.array([start_world, goal_world])]
    for offset in VIA_OFFSETS_M:
        for k in range(VIA_DIRECTIONS):
            angle = 2.0 * math.pi * k / VIA_DIRECTIONS
            via = middle + offset * (math.cos(angle) * u + math.sin(angle) * w)
            candidates.append(np.array([start_world, via, goal_world]))
    need = d_min_m + EE_LINE_MARGIN_M
    far = _far_pairs(candidates, obstacles, need)

    def clear(k: int, polyline: np.ndarray) -> bool:
        return all(far[k][i, j] or o.segment_clearance_m(a, b) >= need
                   for i, (a, b) in enumerate(zip(polyline[:-1], polyline[1:])) for j, o in enumerate(obstacles))

    def length_m(k: int) -> float:
        return float(np.sum(np.linalg.norm(np.diff(candidates[k], axis=0), axis=1)))

    for k in sorted(range(len(candidates)), key=length_m):     # stable: ties keep the candidates' order
        if clear(k, candidates[k]):
            yield candidates[k]


BOUND_SLACK_M = 1e-9
"""A bounding-sphere bound must clear the requirement by this [m] to stand for the exact clearance."""


def _far_pairs(candidates: Sequence[np.ndarray], obstacles: Sequence[Obstacle], need_m: float) -> list[np.ndarray]:
    """Per candidate polyline (k, 3), a (k - 1, m) mask of the (segment, obstacle) pairs whose
    segment clears the obstacle's bounding sphere by need_m [m] (plus BOUND_SLACK_M): those
    keep need_m from the obstacle itself, without its exact (or sampled) clearance."""
    if not obstacles:
        return [np.ones((len(c) - 1, 0), dtype=bool) for c in candidates]
    centres = np.array([o.center_world for o in obstacles], dtype=float)          # (m, 3)
    radii = np.array([o.bounding_radius_m for o in obstacles], dtype=float)       # (m,)
    out = []
    for polyline in candidates:
        a, b = polyline[:-1, None, :], polyline[1:, None, :]                     # (k - 1, 1, 3)
        ab = b - a
        denom = np.maximum(np.sum(ab * ab, axis=2), 1e-300)
        s = np.clip(np.sum((centres[None] - a) * ab, axis=2) / denom, 0.0, 1.0)   # (k - 1, m)
        gap = np.linalg.norm(a + s[..., None] * ab - centres[None], axis=2) - radii[None]
        out.append(gap >= need_m + BOUND_SLACK_M)
    return out


_DAMPED_EYE = DAMPING_M ** 2 * np.eye(3)
"""The least-squares step's damping term (3, 3) [m^2]."""


def _step(jac: np.ndarray, error_m: np.ndarray, null_rad: np.ndarray) -> np.ndarray:
    """The damped least-squares joint step [rad] for the EE error [m], plus NULL_GAIN of null_rad
    [rad] in the Jacobian's (3, n) null space."""
    gram = jac @ jac.T + _DAMPED_EYE
    projector = np.eye(jac.shape[1]) - jac.T @ np.linalg.solve(gram, jac)
    out: np.ndarray = jac.T @ np.linalg.solve(gram, error_m) + projector @ (NULL_GAIN * null_rad)
    return out


def _targets(polyline: np.ndarray) -> list[np.ndarray]:
    """Points [m] every STEP_M along the polyline (its end included)."""
    out: list[np.ndarray] = []
    for a, b in zip(polyline[:-1], polyline[1:]):
        steps = max(1, int(math.ceil(float(np.linalg.norm(b - a)) / STEP_M)))
        out.extend(a + (b - a) * (k / steps) for k in range(1, steps + 1))
    return out


def follow_polyline(q_start_rad: np.ndarray, polyline: np.ndarray, q_null_rad: np.ndarray, valid: Valid,
                    kinematics: Kinematics, resolution_rad: float, lower_rad: np.ndarray,
                    upper_rad: np.ndarray) -> np.ndarray | None:
    """The joint path (k, n) [rad] that takes the EE along `polyline` (m, 3) [m] from q_start,
    every state valid (motions checked every resolution_rad of joint-space distance); None
    when a state is not valid or the goal is not reached (see the module docstring)."""
    q = np.array(q_start_rad, dtype=float)
    path = [q.copy()]
    n = len(q)
    first_invalid = getattr(valid, "first_invalid", None)      # a motion's states in one batch

    def step_to(x_target: np.ndarray) -> tuple[bool, float]:
        nonlocal q
        x, jac = kinematics(q)
        error = x_target - x
        free = np.ones(n, dtype=bool)
        for held in range(LIMIT_PASSES):    # joints a step would push through a limit are held
            dq = _step(jac * free, error, (q_null_rad - q) * free) if held else _step(jac, error, q_null_rad - q)
            moved = q + dq
            blocked = free & ((moved < lower_rad) | (moved > upper_rad))
            if not blocked.any():
                break
            free &= ~blocked
        q_next = np.minimum(np.maximum(q + dq, lower_rad), upper_rad)    # np.clip's values, without its dispatch
        pieces = max(1, int(math.ceil(float(np.linalg.norm(q_next - q)) / resolution_rad)))
        states = q + (q_next - q) * (np.arange(1, pieces + 1) / pieces)[:, None]    # (pieces, n)
        if first_invalid is not None:
            if first_invalid(states) < pieces:
                return False, math.inf
        elif not all(valid(s) for s in states):
            return False, math.inf
        q = q_next
        path.append(q.copy())
        return True, float(np.linalg.norm(error))

    for target in _targets(polyline):
        ok, _ = step_to(target)
        if not ok:
            return None
    goal = polyline[-1]
    for _ in range(FINAL_ITERATIONS):
        x, _ = kinematics(q)
        if float(np.linalg.norm(goal - x)) <= FINAL_TOLERANCE_M:
            return np.array(path)
        ok, _ = step_to(goal)
        if not ok:
            return None
    x, _ = kinematics(q)
    return np.array(path) if float(np.linalg.norm(goal - x)) <= FINAL_TOLERANCE_M else None
