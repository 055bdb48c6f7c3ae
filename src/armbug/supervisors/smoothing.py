"""Shortening and smoothing a joint path's vertices so that the EE's path is short and the time law fast.

After OMPL's simplification a plan is a polyline in joint space with a few vertices.
`ee_shortcut` removes vertices whose removal shortens the EE's path (EE path length: FK at
EE_SAMPLE_RAD steps), when the straight joint segment that replaces them is valid (the same
checker and resolution as the planner's). `random_ee_shortcut` then joins random pairs of
points of the polyline by straight joint segments when that shortens the EE's path between them
and the segment is valid (a seeded generator, a check budget). `ee_smooth` then optimises the
path's knots for the EE's path length with the clearance as the constraint (damped least-squares
steps of each knot's EE towards the EE's straight line, then towards its neighbours' middle,
kept where the arm stays valid): a joint-space path swings the EE, and moving the knots in
task space takes much of the swing out. `round_corners` replaces each interior vertex by a
quadratic Bézier arc from CORNER_RAD before it to CORNER_RAD after it (bounded curvature: the
time law does not stop at a corner), checks the arc's states, and halves the rounding
(CORNER_HALVINGS times) where an arc is not valid -- at the last halving the corner stays sharp.
The result is dense (no joint moves more than WAYPOINT_STEP_RAD between neighbours).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

EE_SAMPLE_RAD = 0.05
"""Joint-space step [rad] (largest joint) at which an EE path length is sampled."""
CORNER_RAD = 0.15
"""A corner is rounded from this far [rad] (joint-space distance) before the vertex to as far after it ..."""
CORNER_FRACTION = 0.4
"""... at most this fraction of each adjacent segment."""
CORNER_HALVINGS = 3
"""Halvings of the rounding when an arc is not valid; then the corner stays sharp."""
SHORTCUT_GAIN = 0.02
"""A random shortcut is taken when it shortens the EE path between its ends by this fraction."""
WAYPOINT_STEP_RAD = 0.01
"""The returned path moves no joint more than this [rad] between waypoints."""

Valid = Callable[[np.ndarray], bool]
"""A configuration's validity (the planner's checker)."""
EePosition = Callable[[np.ndarray], np.ndarray]
"""A configuration's EE position (3,) [m]."""


def _segment(a: np.ndarray, b: np.ndarray, step_rad: float) -> np.ndarray:
    """States (k + 1, n) from a to b, no joint moving more than step_rad between neighbours."""
    k = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / step_rad)))
    out: np.ndarray = a + (b - a) * np.linspace(0.0, 1.0, k + 1)[:, None]
    return out


def segment_states(a: np.ndarray, b: np.ndarray, step_rad: float) -> np.ndarray:
    """States (k + 1, n) from a to b, no joint moving more than step_rad between neighbours (`_segment`)."""
    return _segment(a, b, step_rad)


def _sampled_ee(states: np.ndarray, ee_position: EePosition) -> np.ndarray:
    """The EE points (k, 3) [m] of the joint states (m, n) sampled at EE_SAMPLE_RAD per segment
    (every segment's samples, its end left out, then the last state): from the callable's
    remembered segments when it has `segment_points` (supervisors/ee_points.py: the same values)."""
    segment_points = getattr(ee_position, "segment_points", None)
    if segment_points is not None:
        return np.vstack([segment_points(a, b, EE_SAMPLE_RAD) for a, b in zip(states[:-1], states[1:])]
                         + [ee_position(states[-1])[None]])
    dense = np.vstack([_segment(a, b, EE_SAMPLE_RAD)[:-1] for a, b in zip(states[:-1], states[1:])] + [states[-1:]])
    return np.array([ee_position(q) for q in dense])


def ee_length_m(states: np.ndarray, ee_position: EePosition) -> float:
    """The EE path length [m] through the joint states (k, n), each segment sampled at EE_SAMPLE_RAD."""
    x = _sampled_ee(states, ee_position)
    return float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))


def _chord_m(a: np.ndarray, b: np.ndarray, ee_position: EePosition) -> float:
    """The EE's straight distance [m] between joint states a and b: a lower bound of
    `ee_length_m` of the segment (a sampled path is never shorter than its chord), so a test
    it fails the sampled length fails too (the same decisions, fewer kinematics)."""
    return float(np.linalg.norm(ee_position(b) - ee_position(a)))


def motion_valid(a: np.ndarray, b: np.ndarray, valid: Valid, resolution_rad: float) -> bool:
    """Every state from a to b at resolution_rad [rad] (largest joint) valid (the ends excluded;
    in one batch when `valid` has `first_invalid(states) -> index`, ompl_fallback.RelaxedValidity)."""
    states = _segment(a, b, resolution_rad)[1:-1]
    first_invalid = getattr(valid, "first_invalid", None)
    if first_invalid is not None:
        return bool(first_invalid(states) == len(states))
    return all(valid(q) for q in states)


def ee_shortcut(vertices: np.ndarray, valid: Valid, ee_position: EePosition, resolution_rad: float) -> np.ndarray:
    """Greedy vertex removal (k, n) -> (k', n): from the start, join each kept vertex to the
    farthest later one whose straight joint segment is valid and shortens the EE path."""
    out = [vertices[0]]
    i = 0
    while i < len(vertices) - 1:
        nxt = i + 1
        for j in range(len(vertices) - 1, i + 1, -1):
            along_m = ee_length_m(vertices[i:j + 1], ee_position)
            if (_chord_m(vertices[i], vertices[j], ee_position) < along_m
                    and ee_length_m(np.array([vertices[i], vertices[j]]), ee_position) < along_m
                    and motion_valid(vertices[i], vertices[j], valid, resolution_rad)):
                nxt = j
                break
        out.append(vertices[nxt])
        i = nxt
    return np.array(out)


def _knots(vertices: np.ndarray, step_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples (k, n) of the polyline no more than step_rad apart (largest joint), and each one's
    polyline parameter (k,): the vertex index plus the fraction of the segment it starts."""
    samples, params = [], []
    for i, (a, b) in enumerate(zip(vertices[:-1], vertices[1:])):
        segment = _segment(a, b, step_rad)[:-1]
        samples.append(segment)
        params.append(i + np.linspace(0.0, 1.0, len(segment) + 1)[:-1])
    samples.append(vertices[-1:])
    params.append(np.array([len(vertices) - 1.0]))
    return np.vstack(samples), np.concatenate(params)


def _at(vertices: np.ndarray, s: float) -> np.ndarray:
    """The polyline's point at parameter s (vertex index plus fraction)."""
    i = min(int(s), len(vertices) - 2)
    out: np.ndarray = vertices[i] + (s - i) * (vertices[i + 1] - vertices[i])
    return out


def random_ee_shortcut(vertices: np.ndarray, valid: Valid, ee_position: EePosition, resolution_rad: float,
                       rng: np.random.Generator, attempts: int, check_budget: Callable[[], bool]) -> np.ndarray:
    """Random shortcuts (k, n) -> (k', n) with the EE path as the cost: `attempts` times, two
    random points of the polyline (by its parameter) are joined by a straight joint segment
    when that shortens the EE's path between them by SHORTCUT_GAIN and every state of it is
    valid; stops early when `check_budget()` says the checks are spent. Deterministic for the
    generator's state."""
    path = np.array(vertices, dtype=float)
    params, cumulative = _ee_arc(path, ee_position)
    for _ in range(attempts):
        if len(path) < 2 or check_budget():
            break
        s_a, s_b = np.sort(rng.uniform(0.0, len(path) - 1.0, size=2))
        if int(s_a) == int(s_b) and int(s_b) < len(path) - 1:
            continue                                         # one straight segment already
        a, b = _at(path, float(s_a)), _at(path, float(s_b))
        along_m = float(np.interp(s_b, params, cumulative) - np.interp(s_a, params, cumulative))
        wanted_m = (1.0 - SHORTCUT_GAIN) * along_m
        if _chord_m(a, b, ee_position) > wanted_m or ee_length_m(np.array([a, b]), ee_position) > wanted_m:
            continue
        if not motion_valid(a, b, valid, resolution_rad) or not valid(a) or not valid(b):
            continue
        i, j = int(s_a), int(s_b)
        path = np.vstack([path[:i + 1], a[None], b[None], path[j + 1:]])
        keep = np.ones(len(path), dtype=bool)                # no repeated knots
        keep[1:] = np.any(np.abs(np.diff(path, axis=0)) > 1e-12, axis=1)
        path = path[keep]
        params, cumulative = _ee_arc(path, ee_position)
    return path


def _ee_arc(path: np.ndarray, ee_position: EePosition) -> tuple[np.ndarray, np.ndarray]:
    """The polyline's sample parameters (k,) and the EE's arc length [m] (k,) at each."""
    _, params = _knots(path, EE_SAMPLE_RAD)
    x = _sampled_ee(path, ee_position)                       # the EE points of those samples
    return params, np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])


def _arc(a: np.ndarray, v: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quadratic Bézier from a through control v to b, dense at WAYPOINT_STEP_RAD."""
    k = max(2, int(math.ceil(float(np.max(np.abs(b - a))) / WAYPOINT_STEP_RAD)) * 2)
    t = np.linspace(0.0, 1.0, k + 1)[:, None]
    out: np.ndarray = (1 - t) ** 2 * a + 2 * (1 - t) * t * v + t ** 2 * b
    return out


def round_corners(vertices: np.ndarray, valid: Valid) -> np.ndarray:
    """The polyline (k, n) with its interior corners rounded (see the module docstring), dense."""
    if len(vertices) < 3:
        return _segment(vertices[0], vertices[-1], WAYPOINT_STEP_RAD)
    pieces: list[np.ndarray] = []
    cursor = vertices[0]
    for prev, v, nxt in zip(vertices[:-2], vertices[1:-1], vertices[2:]):
        into, out = v - prev, nxt - v
        radius = min(CORNER_RAD, CORNER_FRACTION * float(np.linalg.norm(into)),
                     CORNER_FRACTION * float(np.linalg.norm(out)))
        arc = None
        for _ in range(CORNER_HALVINGS):
            a = v - into / max(float(np.linalg.norm(into)), 1e-12) * radius
            b = v + out / max(float(np.linalg.norm(out)), 1e-12) * radius
            candidate = _arc(a, v, b)
            if all(valid(q) for q in candidate[1:-1]):
                arc = candidate
                break
            radius *= 0.5
        if arc is None:
            arc = np.array([v])
        pieces.append(_segment(cursor, arc[0], WAYPOINT_STEP_RAD)[:-1])
        pieces.append(arc[:-1])
        cursor = arc[-1]
    pieces.append(_segment(cursor, vertices[-1], WAYPOINT_STEP_RAD))
    return np.vstack(pieces)


EE_SMOOTH_KNOT_RAD = 0.15
"""`ee_smooth` moves knots this far apart [rad] (largest joint) along the path."""
LINE_PULL = (0.3, 0.3, 10)
"""Its first stage: each knot's EE moved this fraction of the way to its place on the EE's straight
line (the point at the same fraction of the EE's arc length), its joints this fraction of the way
to their neighbours' middle in the null space, for at most this many sweeps ..."""
MIDDLE_PULL = (1.0, 0.5, 10)
"""... then the EE towards the middle of its neighbours' EE points (curve shortening) likewise."""
EE_SMOOTH_DAMPING_M = 0.01
"""Damping of a knot's least-squares step [m]."""
EE_SMOOTH_GAIN = 0.005
"""A stage ends after a sweep that shortens the EE path by less than this fraction."""

Kinematics = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""q [rad] (n,) -> the EE point (3,) [m] and its linear Jacobian (3, n) [m/rad]."""


def _resample(vertices: np.ndarray, step_rad: float) -> np.ndarray:
    """The polyline's states (k, n), no joint moving more than step_rad between neighbours."""
    return np.vstack([_segment(a, b, step_rad)[:-1] for a, b in zip(vertices[:-1], vertices[1:])]
                     + [vertices[-1:]])


def ee_smooth(vertices: np.ndarray, valid: Valid, kinematics: Kinematics, resolution_rad: float,
              lower_rad: np.ndarray, upper_rad: np.ndarray, check_budget: Callable[[], bool],
              knot_valid: Valid | None = None) -> np.ndarray:
    """A short optimisation of the path's knots for the EE's path length, the clearance as the
    constraint: (k, n) -> (k', n), the path resampled into knots EE_SMOOTH_KNOT_RAD apart, its
    ends fixed. Each sweep moves every interior knot by one damped least-squares step of its EE
    (LINE_PULL: towards the EE's straight line; then MIDDLE_PULL: towards its neighbours' middle)
    plus a null-space step of its joints towards its neighbours' middle (the knots stay spread);
    a move is kept when the knot (also by `knot_valid`, if given: a dearer test asked of the knots
    only) and both motions to its neighbours are valid (checked at resolution_rad [rad]), so an
    obstacle stops the EE where the arm would not keep its clearance. Returns the shortest path
    (by `ee_length_m`) of the sweeps; stops when `check_budget()` says the checks are spent.
    Deterministic."""
    path: np.ndarray = _resample(np.asarray(vertices, dtype=float), EE_SMOOTH_KNOT_RAD)
    if len(path) < 3:
        return path

    def ee_position(q: np.ndarray) -> np.ndarray:
        x: np.ndarray = kinematics(q)[0]
        return x

    ee = np.array([ee_position(q) for q in path])
    best: np.ndarray = path.copy()
    best_m = ee_length_m(path, ee_position)
    for to_line, (ee_step, joint_step, sweeps) in ((True, LINE_PULL), (False, MIDDLE_PULL)):
        before_m = best_m
        for _ in range(sweeps):
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ee, axis=0), axis=1))])
            for i in range(1, len(path) - 1):
                if check_budget():
                    return best
                prev, q, nxt = path[i - 1], path[i], path[i + 1]
                x, jac = kinematics(q)
                if to_line:
                    aim = ee[0] + (arc[i] / max(float(arc[-1]), 1e-12)) * (ee[-1] - ee[0])
                else:
                    aim = 0.5 * (ee[i - 1] + ee[i + 1])
                gram = jac @ jac.T + EE_SMOOTH_DAMPING_M ** 2 * np.eye(3)
                projector = np.eye(len(q)) - jac.T @ np.linalg.solve(gram, jac)
                step = (jac.T @ np.linalg.solve(gram, ee_step * (aim - x))
                        + projector @ (joint_step * (0.5 * (prev + nxt) - q)))
                moved = np.clip(q + step, lower_rad, upper_rad)
                if valid(moved) and motion_valid(prev, moved, valid, resolution_rad) and motion_valid(
                        moved, nxt, valid, resolution_rad) and (knot_valid is None or knot_valid(moved)):
                    path[i], ee[i] = moved, ee_position(moved)
            after_m = ee_length_m(path, ee_position)
            if after_m < best_m:
                best, best_m = path.copy(), after_m
            if after_m > (1.0 - EE_SMOOTH_GAIN) * before_m:
                break
            before_m = after_m
        path, ee = best.copy(), np.array([ee_position(q) for q in best])
    return best
