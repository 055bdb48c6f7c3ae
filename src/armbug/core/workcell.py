"""The `workcell-moving` suite: the `clutter` suite's static obstacles plus 1-3 obstacles that move
through the arm's way on prescribed motions (core.motion).

For seed N: start, target and the static obstacles are `clutter-N`'s exactly (so the static
scenario to compare with is `clutter-N`). Then, from a generator of its own (seeded [N,
WORKCELL_STREAM]), the moving obstacles:

- the **crosser** (always): a sphere of CROSSER_RADIUS_M standing for a hand or a part,
  crossing the straight start-target line at a fraction CROSS_ALONG of the way, at the time an
  end effector leaving at ARM_SPEED_M_S would be there -- through the EE's path while the arm
  is on its way. Either a hand on a `path`: it waits CROSS_OFFSET_M off the line behind the
  task plane x = -0.4, reaches in at its speed perpendicular to the line and REACH_TILT_RAD
  towards the links (+x), REACH_PAST_M beyond its own radius past the line (where the links
  will be), stays REACH_HOLD_S and withdraws the way it came; or a part on a `sweep` across the
  line within the task plane (amplitude CROSS_OFFSET_M, to and fro for the whole trial);
- up to two more (EXTRA_COUNT): a **tray** (a thin box) on a looped conveyor `path` through
  the line's perpendicular in a plane TRAY_BEHIND_M behind the task plane (-x, away from the
  arm), or a second sphere `sweep`ing across the line at another fraction of the way,
  SECOND_BEHIND_M behind the task plane, at EXTRA_SPEED_M_S.

Speeds are drawn from SPEED_M_S (0.1-0.5 m/s, the crosser at least CROSSER_MIN_SPEED_M_S). A
draw is kept when every moving obstacle's swept segment keeps MOVING_GAP_M from every static
obstacle's bounding ball (nothing moves through a shelf), its whole motion keeps d_min +
END_MARGIN_M from the target (the goal is never blocked for good), and it starts d_min +
END_MARGIN_M away from the start.

Solvable: with the moving obstacles removed the scenario is `clutter-N`, which the `clutter`
suite's construction makes solvable for the EE and which arm-aware + QP reaches at arm clearance
5 cm (docs/results/workcell.md gives the command); every moving obstacle's top speed is below
the arm's escape bound (docs/results/workcell.md: `benchmarks/workcell_bounds.py`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .motion import PathMotion, SweepMotion
from .obstacles import BoxObstacle, Obstacle, SphereObstacle

WORKCELL_STREAM = 26
"""The moving obstacles' generator is seeded [seed, this]: the static part stays clutter-N's."""
ARM_SPEED_M_S = 0.3
"""The crosser reaches the line when an end effector leaving at this speed [m/s] (the planners'
speed cap) would."""
CROSS_ALONG = (0.25, 0.7)
"""The crossing point's fraction of the way from start to target."""
CROSS_OFFSET_M = (0.25, 0.35)
"""How far off the line [m] a crosser waits, is held, or sweeps to."""
REACH_TILT_RAD = (np.pi / 6.0, np.pi / 3.0)
"""A reaching crosser comes from behind the task plane: its direction (perpendicular to the
line) is turned this much [rad] out of the plane towards the links (+x)."""
REACH_PAST_M = 0.05
"""... it reaches its own radius plus this [m] past the line ..."""
REACH_HOLD_S = 0.3
"""... stays there this long [s], and withdraws the way it came at the same speed (then held)."""
PATH_START_S = 1e-3
"""A waiting path's second waypoint comes this long [s] after the first (times strictly increase)."""
CROSSER_RADIUS_M = (0.05, 0.12)
ESCAPE_BOUND_M_S = 0.5
"""The suite's speed bound [m/s]: no moving obstacle is faster. It is below the end effector's
worst-direction escape speed within the joint speed limits at every seed's start and target
configuration (0.529 m/s over seeds 0-49: `python benchmarks/workcell_bounds.py --seeds 50`)."""
SPEED_M_S = (0.1, ESCAPE_BOUND_M_S)
"""Every moving obstacle's top speed is drawn from this range [m/s]."""
CROSSER_MIN_SPEED_M_S = 0.2
"""The crosser's speed is at least this [m/s] (slower ones would cross long after the arm)."""
EXTRA_COUNT = (0, 2)
"""Moving obstacles besides the crosser."""
TRAY_HALF_EXTENTS_M = ((0.08, 0.1), (0.06, 0.08), (0.01, 0.015))
"""A tray's half extents [m]: long along its travel, wide, thin."""
TRAY_BEHIND_M = (0.2, 0.3)
"""A tray runs in a plane this far [m] behind the task plane (towards -x)."""
TRAY_SPEED_M_S = (0.1, 0.3)
EXTRA_SPEED_M_S = (0.1, 0.4)
"""A second sphere's top speed [m/s]."""
SECOND_RADIUS_M = (0.05, 0.08)
SECOND_ALONG = (0.2, 0.8)
SECOND_BEHIND_M = (0.1, 0.2)
"""A second sphere sweeps this far [m] behind the task plane."""
MOVING_GAP_M = 0.02
"""A moving obstacle's swept segment keeps this much [m] beyond its own and a static obstacle's
bounding radii from the static obstacle's centre."""
END_MARGIN_M = 0.03
"""Moving obstacles keep d_min + this [m] from the target always and from the start at t = 0."""
MAX_DRAWS = 1000
"""Rejection-sampling budget for the moving obstacles."""


def _across(start: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """The unit vector perpendicular to the line within the x = const task plane (3,)."""
    axis = (target - start) / np.linalg.norm(target - start)
    across = np.cross(np.array([1.0, 0.0, 0.0]), axis)
    return np.asarray(across / np.linalg.norm(across), dtype=np.float64)


def _crosser(rng: np.random.Generator, start: NDArray[np.float64], target: NDArray[np.float64]) -> Obstacle:
    """The sphere that crosses the EE's straight path while the arm is on its way: a `path` that
    reaches in from behind the task plane through the line and withdraws (a hand), or a `sweep`
    across the line within the task plane (a part going to and fro)."""
    along = rng.uniform(*CROSS_ALONG)
    crossing = start + along * (target - start)
    t_cross = along * float(np.linalg.norm(target - start)) / ARM_SPEED_M_S
    across = _across(start, target) * (1.0 if rng.random() < 0.5 else -1.0)
    speed = rng.uniform(CROSSER_MIN_SPEED_M_S, SPEED_M_S[1])
    offset = rng.uniform(*CROSS_OFFSET_M)
    radius = float(rng.uniform(*CROSSER_RADIUS_M))
    if rng.random() < 0.5:
        tilt = rng.uniform(*REACH_TILT_RAD)                       # from behind (-x), towards the links
        side = np.cos(tilt) * across + np.sin(tilt) * np.array([1.0, 0.0, 0.0])
        t_leave = max(0.0, t_cross - offset / speed)
        first = crossing - side * speed * (t_cross - t_leave)
        deepest = crossing + side * (radius + REACH_PAST_M)
        t_deep = t_cross + (radius + REACH_PAST_M) / speed
        t_back = t_deep + float(np.linalg.norm(deepest - first)) / speed
        times = np.array([0.0, t_leave + PATH_START_S, t_deep, t_deep + REACH_HOLD_S, t_back + REACH_HOLD_S])
        points = np.array([first, first, deepest, deepest, first])
        return SphereObstacle(first, radius_m=radius, motion=PathMotion(times, points, "hold"))
    omega = speed / offset                   # a sweep: A w = speed, through the line at t_cross
    phase = float(np.pi - omega * t_cross)   # sin(w t_cross + phase) = 0
    motion = SweepMotion(-across, offset, 2.0 * np.pi / omega, phase)
    center0 = crossing - across * offset * np.sin(phase)
    return SphereObstacle(center0, radius_m=radius, motion=motion)


def _tray(rng: np.random.Generator, start: NDArray[np.float64], target: NDArray[np.float64]) -> Obstacle:
    """A thin box on a looped conveyor path across the line, behind the task plane."""
    along = rng.uniform(0.2, 0.8)
    behind = np.array([-rng.uniform(*TRAY_BEHIND_M), 0.0, 0.0])
    middle = start + along * (target - start) + behind
    side = _across(start, target)
    reach = rng.uniform(*CROSS_OFFSET_M)
    speed = rng.uniform(*TRAY_SPEED_M_S)
    a, b = middle - side * reach, middle + side * reach
    leg_s = 2.0 * reach / speed
    start_at = rng.uniform(0.0, 1.0)         # where on the loop it is at t = 0 (fraction of a leg)
    first = a + start_at * (b - a)
    times = np.array([0.0, (1.0 - start_at) * leg_s, (2.0 - start_at) * leg_s, 2.0 * leg_s])
    points = np.array([first, b, a, first])
    half = np.array([rng.uniform(*r) for r in TRAY_HALF_EXTENTS_M])
    rotation_to_side = _quat_x_to(side)
    return BoxObstacle(first, half_extents_m=half, quat_xyzw=rotation_to_side,
                       motion=PathMotion(times, points, "loop"))


def _quat_x_to(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """The quaternion [x, y, z, w] turning +x onto the unit `direction` (3,) about +x's normal."""
    x = np.array([1.0, 0.0, 0.0])
    axis = np.cross(x, direction)
    s, c = float(np.linalg.norm(axis)), float(x @ direction)
    if s < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0]) if c > 0 else np.array([0.0, 0.0, 1.0, 0.0])
    half = 0.5 * np.arctan2(s, c)
    return np.concatenate([axis / s * np.sin(half), [np.cos(half)]])


def _second(rng: np.random.Generator, start: NDArray[np.float64], target: NDArray[np.float64]) -> Obstacle:
    """A second sphere sweeping across the line a little behind the task plane."""
    along = rng.uniform(*SECOND_ALONG)
    middle = start + along * (target - start) + np.array([-rng.uniform(*SECOND_BEHIND_M), 0.0, 0.0])
    amplitude = rng.uniform(*CROSS_OFFSET_M)
    speed = rng.uniform(*EXTRA_SPEED_M_S)
    phase = float(rng.uniform(0.0, 2.0 * np.pi))
    motion = SweepMotion(_across(start, target), amplitude, 2.0 * np.pi * amplitude / speed, phase)
    center0 = middle + motion.axis_world * amplitude * np.sin(phase)
    return SphereObstacle(center0, radius_m=float(rng.uniform(*SECOND_RADIUS_M)), motion=motion)


def _samples(obstacle: Obstacle) -> NDArray[np.float64]:
    """The polyline (k, 3) [m] the centre moves along: a path's waypoints, a sweep's two ends."""
    motion = obstacle.motion
    if isinstance(motion, PathMotion):
        return np.asarray(motion.points_world, dtype=np.float64)
    if not isinstance(motion, SweepMotion):
        return np.array([obstacle.center_world])
    middle = obstacle.origin - motion.amplitude_m * np.sin(motion.phase_rad) * motion.axis_world
    reach = motion.amplitude_m * motion.axis_world
    return np.array([middle - reach, middle + reach])


def _polyline_clearance_m(obstacle: Obstacle, centres: NDArray[np.float64]) -> float:
    """The smallest surface distance [m] of `obstacle` from the polyline through `centres` (k, 3)."""
    return min(obstacle.segment_clearance_m(a, b) for a, b in zip(centres[:-1], centres[1:])) \
        if len(centres) > 1 else obstacle.surface_distance_m(centres[0])


def _acceptable(obstacle: Obstacle, static: tuple[Obstacle, ...], start: NDArray[np.float64],
                target: NDArray[np.float64], d_min_m: float) -> bool:
    """Clear of the static obstacles' surfaces, of the target always, of the start at t = 0."""
    centres = _samples(obstacle)
    radius = obstacle.bounding_radius_m
    keep = d_min_m + END_MARGIN_M + radius
    if float(np.linalg.norm(obstacle.center_world - start)) < keep:
        return False
    target_ball = SphereObstacle(target, radius_m=keep)
    if _polyline_clearance_m(target_ball, centres) < 0.0:
        return False
    return all(_polyline_clearance_m(o, centres) >= radius + MOVING_GAP_M for o in static)


def workcell_moving_obstacles(seed: int, start: NDArray[np.float64], target: NDArray[np.float64],
                              static: tuple[Obstacle, ...], d_min_m: float) -> tuple[Obstacle, ...]:
    """The moving obstacles of `workcell-moving` seed `seed` (see the module docstring)."""
    rng = np.random.default_rng([seed, WORKCELL_STREAM])
    extras = int(rng.integers(EXTRA_COUNT[0], EXTRA_COUNT[1] + 1))
    makers = [_crosser] + [(_tray if rng.random() < 0.5 else _second) for _ in range(extras)]
    moving: list[Obstacle] = []
    for make in makers:
        for _ in range(MAX_DRAWS):
            candidate = make(rng, start, target)
            if _acceptable(candidate, static, start, target, d_min_m):
                moving.append(candidate)
                break
        else:
            if make is _crosser:
                raise RuntimeError(f"workcell-moving {seed}: no crosser in {MAX_DRAWS} draws")
    return tuple(moving)
