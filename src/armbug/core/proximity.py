"""Link–obstacle proximity: the data a simulation measures and a controller constrains."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CAPSULE_BACKENDS = ("auto", "pinocchio", "pybullet")
"""Who computes the capsule link model's distances: Pinocchio + coal (one C++ call per step;
"auto" picks it when the `dynamics` extra is installed) or a second PyBullet client."""


@dataclass(frozen=True)
class LinkProximity:
    """Closest pair between one robot link and one obstacle, in the world frame [m]."""

    link_index: int          # -1 is the base
    obstacle_index: int
    distance_m: float        # from the obstacle's surface (negative: penetration)
    point_on_link_world: NDArray[np.float64]      # (3,)
    point_on_obstacle_world: NDArray[np.float64]  # (3,)
