"""Swept clearance: each link against where a moving ball will be over a short horizon.

A moving obstacle's ordinary clearance rows hold the arm away from where it is now; their
damper's normal points along its motion when it comes at a link head-on, so the link is pushed
ahead of it -- into static clutter, where it is pinched. A moving ball (radius r [m]) sweeps, over
the next SWEPT_HORIZON_S, a corridor: the capsules of radius r along its predicted centres
(`predicted_path`: its prescribed motion when the scenario gives it, else its velocity held).
Each link's capsule (the conservative capsule model, world frame) against that corridor gives a
distance and a normal that points out of the corridor beside it (and along the motion only in
front of it): the QP's swept rows (`QpController`) keep the links out of the corridor before the
ball gets there, under a slack of their own, so that a link already in it gets out as fast as
the true-position rows and the joint limits allow and the true-position rows never give way for
them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..core.capsule_fit import capsule_pair_rows
from ..core.obstacles import Obstacle, SphereObstacle
from .base import PairRow

SWEPT_HORIZON_S = 1.0
"""H [s]: how far ahead a moving ball's corridor is swept."""
SWEPT_SEGMENTS = 5
"""The predicted path over H is a polyline of this many segments (each a capsule of the ball's radius)."""

LinkCapsules = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""The links' capsules in the world frame: link indices (k,), ends a (k, 3) and b (k, 3) [m], radii (k,) [m]."""
MovingBall = tuple[np.ndarray, float, np.ndarray]
"""A moving ball's predicted centres (K + 1, 3) [m] at K + 1 evenly spaced times from now, its radius
[m], and its velocities (K + 1, 3) [m/s] then."""


def swept_pair_rows(capsules: LinkCapsules, balls: Sequence[MovingBall],
                    within_m: float) -> tuple[list[PairRow], list[np.ndarray]]:
    """Every link capsule's closest pair with every moving ball's corridor (the capsules of radius r
    along its predicted centres) nearer than within_m [m]: rows (link, row index, surface distance
    [m], point on the link's capsule (3), point on the corridor (3) [m]), as ControlInput's
    proximity rows but with the second column the row's own index into the velocities returned
    beside them: the predicted velocity [m/s] (3,) where the corridor is nearest (how fast that
    part of it closes in), interpolated along the nearest segment (`_velocity_along`)."""
    links, ends_a, ends_b, radii = capsules
    if not balls or links.size == 0:
        return [], []
    k = links.size
    rows: list[PairRow] = []
    velocities: list[np.ndarray] = []
    for path, radius, path_v in balls:
        segments = path.shape[0] - 1
        link_side = (np.repeat(ends_a, segments, axis=0), np.repeat(ends_b, segments, axis=0),
                     np.repeat(radii, segments))
        ball_side = (np.tile(path[:-1], (k, 1)), np.tile(path[1:], (k, 1)), np.full(k * segments, radius))
        distance, on_link, on_ball = capsule_pair_rows(link_side, ball_side)
        by_link = distance.reshape(k, segments)
        nearest = np.argmin(by_link, axis=1)                                   # (k,) the nearest segment
        for i in np.flatnonzero(by_link[np.arange(k), nearest] < within_m).tolist():
            j = i * segments + int(nearest[i])
            rows.append((float(links[i]), float(len(velocities)), float(distance[j]), *on_link[j].tolist(),
                         *on_ball[j].tolist()))
            velocities.append(_velocity_along(path, path_v, int(nearest[i]), on_ball[j]))
    return rows, velocities


def _velocity_along(path: np.ndarray, path_v: np.ndarray, segment: int, on_ball: np.ndarray) -> np.ndarray:
    """The predicted velocity (3,) [m/s] at the corridor point on_ball (3,) [m] of `segment`: the
    segment's end velocities interpolated at on_ball's projection on its axis. Two segments that tie
    at their shared centre give that centre's velocity either way (the row does not jump with which
    of them argmin picks)."""
    start, end = path[segment], path[segment + 1]
    axis = end - start
    length_sq = float(axis @ axis)
    s = 0.0 if length_sq <= 0.0 else min(max(float((on_ball - start) @ axis) / length_sq, 0.0), 1.0)
    velocity: np.ndarray = (1.0 - s) * path_v[segment] + s * path_v[segment + 1]
    return velocity


def predicted_path(centre_m: np.ndarray, velocity_m_s: np.ndarray, horizon_s: float = SWEPT_HORIZON_S,
                   segments: int = SWEPT_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """A ball's predicted centres (segments + 1, 3) [m] and velocities [m/s] over horizon_s [s] at
    its velocity now held (a sensed obstacle: no prescribed motion known)."""
    times = np.linspace(0.0, horizon_s, segments + 1)
    return centre_m + times[:, None] * velocity_m_s, np.tile(velocity_m_s, (segments + 1, 1))


def corridor_balls(obstacles: Sequence[Obstacle], estimates_m_s: Sequence[np.ndarray] | None = None,
                   horizon_s: float = SWEPT_HORIZON_S, segments: int = SWEPT_SEGMENTS) -> list[MovingBall]:
    """Each moving sphere's predicted centres and velocities over horizon_s [s]: its prescribed
    motion ahead of its own time (`Obstacle.position_at`; a constant velocity extrapolates), or,
    given the sensor's velocity estimates (one (3,) [m/s] per obstacle), that velocity held from
    where it is now."""
    times = np.linspace(0.0, horizon_s, segments + 1).tolist()
    balls: list[MovingBall] = []
    for k, o in enumerate(obstacles):
        if not isinstance(o, SphereObstacle) or not o.moving:
            continue
        if estimates_m_s is None:
            path = np.array([o.position_at(o.time_s + t) for t in times])
            path_v = np.array([o.velocity_at(o.time_s + t) for t in times])
        else:
            path, path_v = predicted_path(o.center_world, np.asarray(estimates_m_s[k], dtype=float), horizon_s,
                                          segments)
        balls.append((path, o.radius_m, path_v))
    return balls


def has_moving_ball(obstacles: Sequence[Obstacle]) -> bool:
    """Some obstacle is a moving sphere: a corridor for the swept rows (none for boxes or still ones)."""
    return any(isinstance(o, SphereObstacle) and o.moving for o in obstacles)


def corridor_rows(capsules: Callable[[], LinkCapsules], obstacles: Sequence[Obstacle],
                  estimates_m_s: Sequence[np.ndarray] | None, horizon_s: float,
                  within_m: float) -> tuple[list[PairRow], list[np.ndarray]] | None:
    """The swept rows of one control step (`swept_pair_rows` on `corridor_balls`), or None when the
    horizon [s] is 0 or no obstacle is a moving sphere; `capsules` gives the links' capsules in the
    world frame (called only when there is a corridor). The PyBullet trial and the Avoider call it."""
    if horizon_s <= 0.0 or not has_moving_ball(obstacles):
        return None
    return swept_pair_rows(capsules(), corridor_balls(obstacles, estimates_m_s, horizon_s), within_m)
