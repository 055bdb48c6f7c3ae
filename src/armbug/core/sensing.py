"""Noisy sensing and the estimate the planner sees.

With `--noise SIGMA`, every step the end-effector position and each obstacle centre are
measured with independent Gaussian noise (std SIGMA [m], from the trial's seeded generator).
A robot would not steer on raw 240 Hz measurements: the planner gets an alpha-filter
estimate instead. The end effector's estimate is predicted with the commanded velocity and
corrected towards the measurement by alpha = dt / tau; obstacle centres, assumed static, are
averaged the same way. tau = `filter_time_s` (0: the raw measurements).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .obstacles import Obstacle

FILTER_TIME_S = 0.05
"""tau [s]: cuts 10 mm white noise at 240 Hz to ~2 mm and lags a moving obstacle by v tau."""


class NoisySensor:
    """Measurements with Gaussian noise, filtered (see the module docstring)."""

    def __init__(self, sigma_m: float, rng: np.random.Generator, timestep_s: float,
                 filter_time_s: float = FILTER_TIME_S) -> None:
        self.sigma_m = sigma_m
        self.rng = rng
        self.timestep_s = timestep_s
        self.alpha = 1.0 if filter_time_s <= 0.0 else min(1.0, timestep_s / filter_time_s)
        self._x_est: NDArray[np.float64] | None = None
        self._obstacles_est: list[Obstacle] = []

    def sense(self, x_world: NDArray[np.float64],
              obstacles: Sequence[Obstacle]) -> tuple[NDArray[np.float64], list[Obstacle]]:
        """The estimated EE position [m] and obstacles after this step's measurements."""
        x_meas = x_world + self.rng.normal(0.0, self.sigma_m, 3)
        centres = [o.center_world + self.rng.normal(0.0, self.sigma_m, 3) for o in obstacles]
        if self._x_est is None:
            self._x_est = x_meas
            self._obstacles_est = [o.clone() for o in obstacles]
            for est, c in zip(self._obstacles_est, centres):
                est.center_world = c
        else:
            self._x_est = self._x_est + self.alpha * (x_meas - self._x_est)
            for est, c in zip(self._obstacles_est, centres):
                est.center_world = est.center_world + self.alpha * (c - est.center_world)
        return self._x_est.copy(), self._obstacles_est

    def predict(self, v_cmd_world: NDArray[np.float64]) -> None:
        """Move the EE estimate by the commanded velocity [m/s] over one step."""
        if self._x_est is not None:
            self._x_est = self._x_est + v_cmd_world * self.timestep_s
