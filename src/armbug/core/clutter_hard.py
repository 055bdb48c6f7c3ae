"""The `clutter-hard` suite: 4-8 obstacles where the whole arm passes, solvable by construction.

Construction (numpy, and scipy's KD-tree for the nearest witness points; no simulation):
1. Two configurations q_s, q_t are drawn round the home posture; their end-effector points
   (core.iiwa's forward kinematics) are start and target, in a wide part of the workspace.
2. The witness: the joint-space motion q_s -> q_v -> q_t (q_v a random via configuration), sampled so densely that no
   point of the arm moves more than WITNESS_STEP_M between samples.
3. Obstacles are drawn one by one -- boxes straddling the start-target line, posts beside
   the elbow's path, balls beside the links on the arm's side, a shelf slot round the target --
   and each is kept only if, at every witness sample, every link's conservative capsule
   (core.iiwa.LINK_CAPSULES_M, which holds the mesh) keeps HARD_ARM_CLEARANCE_M +
   WITNESS_MARGIN_M and the EE point keeps d_min + WITNESS_MARGIN_M from it.
Hence the witness is a motion of the whole arm that keeps every link HARD_ARM_CLEARANCE_M
(the margin covers motion between samples and the capsule axis sampling) and the EE point
d_min from every obstacle, from start to target: each scenario is solvable at that arm
clearance. (The trial's own IK may pick other start/target configurations; the tests plan
from those with RRT-Connect.) At least one obstacle blocks the straight line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import iiwa
from .geometry import random_quaternion_xyzw
from .obstacles import BoxObstacle, Obstacle, SphereObstacle

HARD_D_MIN_M = 0.1
"""End-effector clearance of the suite [m] (the clutter suite's)."""
HARD_ARM_CLEARANCE_M = 0.05
"""Arm clearance [m] at which every scenario is solvable by construction."""
WITNESS_MARGIN_M = 0.03
"""Extra clearance [m] the witness keeps: it covers motion between samples (<= WITNESS_STEP_M)."""
WITNESS_STEP_M = 0.025
"""No arm point moves more than this [m] between witness samples (reach x joint motion)."""
ARM_REACH_M = 1.35
"""No point of the arm is farther than this [m] from any joint axis (bounds point motion)."""
AXIS_SAMPLES = 5
"""Points per capsule axis in the clearance test; their spacing/2 is added to the requirement."""
HOME_SPAN_RAD = np.array([1.6, 0.8, 1.6, 0.9, 1.6, 0.9, 0.0])
"""q_s, q_t are drawn within home +- this [rad] (inside the joint limits)."""
VIA_SPAN_RAD = 1.0
"""The witness's via configuration: the ends' mean +- this [rad] per joint."""
WORKSPACE_Z_M = (0.2, 0.9)
MIN_HORIZONTAL_REACH_M = 0.35
"""Start and target: height [m] in WORKSPACE_Z_M and this far [m] or more from the base's axis."""
MIN_SEPARATION_M = 0.4
COUNT = (4, 8)
"""Obstacles per scenario (inclusive)."""
STRADDLE_HALF_M = (0.03, 0.08)
STRADDLE_TRIES = 24
STRADDLE_OFFSET_M = 0.08
"""A straddling box's centre: the best of STRADDLE_TRIES points at most this far [m] off the line."""
POST_HALF_M = (0.02, 0.03)
POST_HALF_HEIGHT_M = (0.06, 0.2)
"""Posts shorter than the lower bound [m] (half height) are drawn again."""
SIDE_RADIUS_M = (0.03, 0.06)
SIDE_EXTRA_M = 0.03
"""Side balls start this much [m] beyond the link's capsule plus the clearances."""
MIN_HALF_M = 0.015
"""Boxes thinner than this [m] (half extent) are drawn again."""
NEAR_EXTRA_M = (0.02, 0.12)
"""Posts and side balls are placed this much [m] beyond the witness's required clearance."""
POST_REACH_EXTRA_M = (0.06, 0.2)
"""A post's axis lies this much [m] beyond the elbow link's capsule plus the clearances."""
SLOT_PROBABILITY = 0.5
SLOT_HALF_M = (0.12, 0.12, 0.01)
SLOT_GAP_M = 0.04
"""Shelf plates lie d_min + this [m] above and below the target."""
MAX_WITNESS_SAMPLES = 300
"""Longer witnesses are drawn again (their check would be slow)."""
MAX_DRAWS = 2000
"""Start/target draws per scenario, and obstacle candidates per draw."""
MAX_OBSTACLE_DRAWS = 60
KD_NEAREST = 8
"""Nearest witness points whose least term bounds the ball the KD-tree is asked for."""
KD_RADIUS_SLACK = 1.0 + 1e-9
KD_RADIUS_SLACK_M = 1e-9
"""The KD-tree's ball query is widened by this (relative, and [m]) so that its own rounding
cannot drop a point at the radius: the exact terms decide."""


def _segment(q_a: NDArray[np.float64], q_b: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Configurations along q_a -> q_b, no arm point moving more than WITNESS_STEP_M between them
    (a point moves at most ARM_REACH_M times the summed joint motion)."""
    steps = max(1, int(math.ceil(ARM_REACH_M * float(np.sum(np.abs(q_b - q_a))) / WITNESS_STEP_M)))
    return [q_a + (q_b - q_a) * (k / steps) for k in range(steps + 1)]


def _witness(q_s: NDArray[np.float64], q_v: NDArray[np.float64], q_t: NDArray[np.float64]) -> list[
        NDArray[np.float64]]:
    """The witness motion q_s -> q_v -> q_t (a via configuration, so the EE leaves the straight line)."""
    return _segment(q_s, q_v) + _segment(q_v, q_t)[1:]


@dataclass(frozen=True)
class WitnessSweep:
    """The witness's capsule-axis points (N, 3) [m] with each one's required surface distance
    (N,) [m] and the largest of those [m], its EE points (S, 3) [m], and a KD-tree of the axis
    points (scipy's cKDTree)."""

    points: NDArray[np.float64]
    need: NDArray[np.float64]
    need_max_m: float
    ee: NDArray[np.float64]
    tree: Any


def _sweep_points(witness: list[NDArray[np.float64]]) -> WitnessSweep:
    """Capsule-axis points of every witness sample with each one's required surface distance,
    and the EE points."""
    from scipy.spatial import cKDTree

    t = np.linspace(0.0, 1.0, AXIS_SAMPLES)
    points, need, ee = [], [], []
    for q in witness:
        for a, b, radius in iiwa.link_capsules_world(q):
            points.append(a[None, :] + t[:, None] * (b - a)[None, :])
            spacing = float(np.linalg.norm(b - a)) / (AXIS_SAMPLES - 1)
            need.append(np.full(AXIS_SAMPLES, radius + HARD_ARM_CLEARANCE_M + WITNESS_MARGIN_M + 0.5 * spacing))
        ee.append(iiwa.link_frames_world(q)[iiwa.EE_LINK_INDEX][1])
    stacked, need_m = np.vstack(points), np.concatenate(need)
    return WitnessSweep(stacked, need_m, float(np.max(need_m)), np.array(ee), cKDTree(stacked))


def surface_distances_m(obstacle: Obstacle, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Surface distance [m] (negative inside) of every point (N, 3) [m] from a sphere or box."""
    if isinstance(obstacle, BoxObstacle):
        rotation = obstacle._rotation_box_to_world
        local = (points - obstacle.center_world) @ rotation                   # (N, 3) box frame
        excess = np.abs(local) - obstacle.half_extents_m
        outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
        out: NDArray[np.float64] = np.where(np.any(excess > 0.0, axis=1), outside, np.max(excess, axis=1))
        return out
    radius = obstacle.radius_m if isinstance(obstacle, SphereObstacle) else 0.0
    dist: NDArray[np.float64] = np.linalg.norm(points - obstacle.center_world, axis=1) - radius
    return dist


def _clear_of_witness(obstacle: Obstacle, sweep: WitnessSweep, d_min: float) -> bool:
    return bool(np.all(surface_distances_m(obstacle, sweep.points) >= sweep.need)
                and np.all(surface_distances_m(obstacle, sweep.ee) >= d_min + WITNESS_MARGIN_M))


def _free_radius_m(point: NDArray[np.float64], sweep: WitnessSweep, d_min: float) -> float:
    """The largest ball round `point` [m] that keeps the witness's clearances [m]: the least
    |p_i - point| - need_i over the axis points, and the EE points' distance less d_min.

    The least term is found among the points the KD-tree returns within f + need_max of
    `point` (f: the least term of the KD_NEAREST nearest points, which lie within that ball
    too): a point farther away has a larger term than f. Each term is computed as over all
    the points, so the answer is the same number."""
    _, nearest = sweep.tree.query(point, k=KD_NEAREST)
    f_ub = float(np.min(np.linalg.norm(sweep.points[nearest] - point, axis=1) - sweep.need[nearest]))
    near = np.asarray(sweep.tree.query_ball_point(point, (f_ub + sweep.need_max_m) * KD_RADIUS_SLACK
                                                  + KD_RADIUS_SLACK_M, return_sorted=False), dtype=np.intp)
    arm = float(np.min(np.linalg.norm(sweep.points[near] - point, axis=1) - sweep.need[near]))
    return min(arm, float(np.min(np.linalg.norm(sweep.ee - point, axis=1))) - d_min - WITNESS_MARGIN_M)


def _ends(rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """q_s, q_t [rad] whose EE points lie in the workspace region, far enough apart."""
    qs = [np.clip(iiwa.HOME_Q_RAD + rng.uniform(-HOME_SPAN_RAD, HOME_SPAN_RAD), iiwa.JOINT_LOWER_RAD + 0.1,
                  iiwa.JOINT_UPPER_RAD - 0.1) for _ in range(2)]
    ends = [iiwa.link_frames_world(q)[iiwa.EE_LINK_INDEX][1] for q in qs]
    for x in ends:
        if not (WORKSPACE_Z_M[0] <= x[2] <= WORKSPACE_Z_M[1]) or math.hypot(x[0], x[1]) < MIN_HORIZONTAL_REACH_M:
            return None
    if float(np.linalg.norm(ends[1] - ends[0])) < MIN_SEPARATION_M:
        return None
    return qs[0], qs[1]


def _candidate(rng: np.random.Generator, kind: str, start: NDArray[np.float64], target: NDArray[np.float64],
               witness: list[NDArray[np.float64]], sweep: WitnessSweep, d_min: float) -> Obstacle:
    """One obstacle of `kind`: straddle, post, side or slot (see the module docstring)."""
    if kind == "straddle":                 # on the line, as large as the witness allows (its ball is clear)
        fractions = rng.uniform(0.25, 0.75, size=STRADDLE_TRIES)
        offsets = rng.normal(size=(STRADDLE_TRIES, 3))
        offsets *= rng.uniform(0.0, STRADDLE_OFFSET_M, size=(STRADDLE_TRIES, 1)) / np.linalg.norm(
            offsets, axis=1, keepdims=True)
        centers = [start + f * (target - start) + o for f, o in zip(fractions, offsets)]
        free = [_free_radius_m(c, sweep, d_min) for c in centers]
        best = int(np.argmax(free))       # the centre is < d_min off the line: the box blocks it
        half = min(STRADDLE_HALF_M[1], free[best] / math.sqrt(3.0)) * rng.uniform(0.7, 1.0, size=3)
        return BoxObstacle(centers[best], half_extents_m=half, quat_xyzw=random_quaternion_xyzw(rng))
    q = witness[int(rng.integers(len(witness)))]
    capsules = iiwa.link_capsules_world(q)
    if kind == "post":                     # beside the elbow, as tall as the witness allows
        a, b, radius = capsules[3]                                       # the elbow's link
        heading = rng.normal(size=2)
        heading /= np.linalg.norm(heading)
        reach = radius + HARD_ARM_CLEARANCE_M + WITNESS_MARGIN_M + rng.uniform(*POST_REACH_EXTRA_M)
        center = 0.5 * (a + b) + reach * np.array([heading[0], heading[1], 0.0])
        post_half = float(rng.uniform(*POST_HALF_M))
        post_free = _free_radius_m(center, sweep, d_min)
        height = min(POST_HALF_HEIGHT_M[1], math.sqrt(max(post_free * post_free - 2.0 * post_half * post_half, 0.0)))
        return BoxObstacle(center, half_extents_m=np.array([post_half, post_half, max(height, MIN_HALF_M)]))
    if kind == "side":
        a, b, radius = capsules[int(rng.integers(2, 6))]
        direction = rng.normal(size=3)
        direction -= (direction @ (b - a)) / max(float((b - a) @ (b - a)), 1e-12) * (b - a)
        direction /= max(float(np.linalg.norm(direction)), 1e-12)
        ball = rng.uniform(*SIDE_RADIUS_M)
        reach = radius + ball + HARD_ARM_CLEARANCE_M + WITNESS_MARGIN_M + SIDE_EXTRA_M + rng.uniform(*NEAR_EXTRA_M)
        return SphereObstacle(a + rng.uniform() * (b - a) + reach * direction, radius_m=ball)
    sign = 1.0 if rng.random() < 0.5 else -1.0                           # slot: one plate of the pair
    offset = np.array([0.0, 0.0, sign * (d_min + SLOT_GAP_M + SLOT_HALF_M[2])])
    away = np.array([target[0], target[1], 0.0])
    away *= SLOT_HALF_M[0] * 0.5 / max(float(np.linalg.norm(away)), 1e-12)
    yaw = math.atan2(float(target[1]), float(target[0]))
    return BoxObstacle(target + offset + away, half_extents_m=np.array(SLOT_HALF_M),
                       quat_xyzw=np.array([0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)]))


def clutter_hard_parts(rng: np.random.Generator, d_min: float = HARD_D_MIN_M) -> tuple[
        NDArray[np.float64], NDArray[np.float64], list[Obstacle], list[NDArray[np.float64]]]:
    """(start, target [m], obstacles, the witness motion's configurations [rad]) of one
    clutter-hard scenario (see the module docstring)."""
    for _ in range(MAX_DRAWS):
        ends = _ends(rng)
        if ends is None:
            continue
        q_s, q_t = ends
        start, target = (iiwa.link_frames_world(q)[iiwa.EE_LINK_INDEX][1] for q in ends)
        q_v = np.clip(0.5 * (q_s + q_t) + rng.uniform(-VIA_SPAN_RAD, VIA_SPAN_RAD), iiwa.JOINT_LOWER_RAD + 0.1,
                      iiwa.JOINT_UPPER_RAD - 0.1)
        witness = _witness(q_s, q_v, q_t)
        if len(witness) > MAX_WITNESS_SAMPLES:
            continue
        sweep = _sweep_points(witness)
        count = int(rng.integers(COUNT[0], COUNT[1] + 1))
        kinds = ["straddle"] + (["slot", "slot"] if rng.random() < SLOT_PROBABILITY else [])
        obstacles: list[Obstacle] = []
        for _ in range(MAX_OBSTACLE_DRAWS):
            kind = kinds[len(obstacles)] if len(obstacles) < len(kinds) else str(
                rng.choice(["straddle", "post", "side", "side"]))
            candidate = _candidate(rng, kind, start, target, witness, sweep, d_min)
            too_small = kind in ("straddle", "post") and float(np.min(candidate.half_extents_m)) < MIN_HALF_M  # type: ignore[attr-defined]
            if kind == "post" and float(candidate.half_extents_m[2]) < POST_HALF_HEIGHT_M[0]:  # type: ignore[attr-defined]
                too_small = True
            if not too_small and _clear_of_witness(candidate, sweep, d_min):
                obstacles.append(candidate)
            if len(obstacles) == count:
                break
        blocking = any(float(np.min(surface_distances_m(o, start + np.linspace(0, 1, 50)[:, None] * (target - start))))
                       < d_min for o in obstacles)
        if len(obstacles) >= COUNT[0] and blocking:      # `count` is the aim; 4 is the least
            return start, target, obstacles, witness
    raise RuntimeError(f"clutter_hard_parts: no valid draw in {MAX_DRAWS} tries")
