"""Link–obstacle proximity: the data a simulation measures and a controller constrains."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CAPSULE_BACKENDS = ("auto", "pinocchio", "pybullet")
"""Who computes the capsule link model's distances: Pinocchio + coal (one C++ call per step;
"auto" picks it when the `dynamics` extra is installed) or a second PyBullet client."""
Capsules = tuple[tuple[tuple[NDArray[np.float64], NDArray[np.float64], float], ...], ...]
"""A capsule link model: per moving link, its capsules (end a (3,), end b (3,) [m] in the
link's URDF frame, radius [m])."""
FixedCapsules = tuple[tuple[int, tuple[tuple[NDArray[np.float64], NDArray[np.float64], float], ...]], ...]
"""Per fixed link (no joint moves it): (PyBullet link index, -1 the root; its capsules (a (3,), b (3,)
[m], radius [m]) in the link's URDF frame)."""
PAIR_COLUMNS = 9
"""A pair row: link, obstacle, distance [m], point on the link (3) and on the obstacle (3) [m]."""


def pair_table_arrays(rows: Sequence[Sequence[float]], offsets_m: Sequence[float] | None = None) -> tuple[
        NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Pair rows (link, obstacle, distance [m], point on link (3), point on obstacle (3) [m]) as
    the proximity arrays from one (m, 9) table: links (m,), obstacles (m,), surface distances
    (m,) [m] (plus each obstacle's contact offset when `offsets_m` is given, else as they are),
    points on the links (m, 3) and on the obstacles (m, 3) [m] (views of the table)."""
    table = np.array(rows, dtype=float).reshape(-1, PAIR_COLUMNS)               # (m, 9)
    index = table[:, :2].astype(np.intp)                                        # (m, 2)
    distance = table[:, 2]
    if offsets_m is not None:
        distance = distance + np.asarray(offsets_m, dtype=float)[index[:, 1]]
    return index[:, 0], index[:, 1], distance, table[:, 3:6], table[:, 6:9]


@dataclass(frozen=True)
class LinkProximity:
    """Closest pair between one robot link and one obstacle, in the world frame [m]."""

    link_index: int          # -1 is the base
    obstacle_index: int
    distance_m: float        # from the obstacle's surface (negative: penetration)
    point_on_link_world: NDArray[np.float64]      # (3,)
    point_on_obstacle_world: NDArray[np.float64]  # (3,)
