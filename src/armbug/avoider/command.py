"""The one place an arm's velocity controller gets its input: `arm_command`.

Both loops call it: `Avoider` (its measurements from Pinocchio + coal) and the PyBullet
trial (its measurements from the simulation, PyBullet staying the simulator and the
recorder of mesh distances). Whatever measures the arm, the controller sees the same
ControlInput built the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..control import ControlInput, Controller, ControlOutput
from ..control.base import PairRow, ProximityArrays

FloatArray = npt.NDArray[np.float64]
PointJacobians = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(link indices (m,), points (m, 3) [m] in world) -> (m, 3, n) linear Jacobians."""


def arm_command(controller: Controller, q_rad: FloatArray, ee_jacobian: FloatArray, v_des_world: FloatArray,
                timestep_s: float, obstacle_velocities: Callable[[], Sequence[FloatArray]],
                ee_clearances: Sequence[tuple[float, Any]],
                d_min_m: float, point_jacobians: PointJacobians, ee_angular_jacobian: FloatArray | None = None,
                ee_position_world: FloatArray | None = None, proximity_rows: list[PairRow] | None = None,
                proximity_batch: ProximityArrays | None = None,
                qd_ref_rad_s: FloatArray | None = None, orientation_error_world: FloatArray | None = None,
                self_rows: list[tuple[float, ...]] | None = None,
                ee_jacobian_6: FloatArray | None = None,
                swept: tuple[list[PairRow], list[FloatArray]] | None = None) -> ControlOutput:
    """The controller's joint velocities [rad/s] for the desired EE velocity v_des [m/s] at q
    [rad]: J (3, n) the EE's linear Jacobian; a controller that needs the obstacles also gets
    the link-obstacle pairs (rows or arrays, world frame [m]), the point Jacobians, the
    obstacles' velocities [m/s] (`obstacle_velocities()`, called only then), the EE's distances
    and normals to each obstacle, d_min [m] and, when given, the EE's angular Jacobian (3, n)
    and position [m]; `qd_ref_rad_s` (n,) a joint-velocity reference [rad/s] (a supervisor's
    tracked plan) for a controller that tracks joint references; `orientation_error_world` (3,)
    [rad] a pose target's error and `self_rows` the near non-adjacent link pairs (ControlInput);
    `ee_jacobian_6` (6, n) the linear and angular Jacobians stacked, when the caller has them so;
    `swept` the links against the moving balls' corridors and the corridors' velocities (control.swept)."""
    inp = ControlInput(q_rad, ee_jacobian, v_des_world, timestep_s)
    inp.qd_ref_rad_s = qd_ref_rad_s
    if controller.needs_proximity:
        inp.proximity_batch = proximity_batch
        inp.proximity_rows = proximity_rows
        inp.point_jacobians = point_jacobians
        inp.obstacle_velocities = obstacle_velocities()
        inp.ee_clearances = ee_clearances
        inp.d_min = d_min_m
        if ee_angular_jacobian is not None:
            inp.ee_angular_jacobian = ee_angular_jacobian
            inp.ee_position_world = ee_position_world
            inp.ee_jacobian_6 = ee_jacobian_6
        inp.orientation_error_world = orientation_error_world
        inp.self_rows = self_rows
        if swept is not None:
            inp.swept_rows, inp.swept_velocities = swept
    return controller.compute(inp)
