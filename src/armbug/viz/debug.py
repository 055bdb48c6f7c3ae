"""The write-up's live debug drawing in the PyBullet GUI: the red trail of the end effector,
blue tangent lines while following the boundary, a marker at each switch point, and the
obstacle's translucent d_min sphere."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from ..core.scenario import Scenario
from ..planners import Mode, PlannerOutput
from ..robots import ArmSimulation, Simulation
from ..robots._pybullet import pb

TRAIL_RGB = (1.0, 0.0, 0.0)
TANGENT_RGB = (0.0, 0.0, 1.0)
SWITCH_RGB = (0.0, 0.7, 0.0)
TRAIL_EVERY_STEPS = 4
"""One trail segment per this many control steps (PyBullet's debug lines are not free)."""
TANGENT_EVERY_STEPS = 12
TANGENT_LENGTH_M = 0.06
TANGENT_ON_SPHERE_M = 0.005
"""A tangent tick is drawn only where the EE is this close [m] to the d_min sphere (really following it;
not the look-ahead approach, where the planner is in FOLLOW_BOUNDARY but heads for the sphere)."""
SWITCH_MARKER_M = 0.02
"""Half-length of the cross drawn at a switch point [m]."""
LINE_WIDTH = 2.0
CAMERA_DISTANCE_YAW_PITCH = (1.1, -90.0, -5.0)
"""GUI camera [m, deg, deg]: from -x, looking at the x = -0.4 plane where the trial happens."""
CAMERA_TARGET_WORLD = [-0.4, 0.0, 0.5]


class DebugDrawer:
    """A trial observer that draws into the GUI of an ArmSimulation and paces the trial to real
    time; a no-op for the point robot (no client)."""

    def __init__(self) -> None:
        self._cid = -1
        self._step = 0
        self._last_trail: NDArray[np.float64] | None = None
        self._last_mode: Mode | None = None
        self._scenario: Scenario | None = None
        self._wall_start_s = time.perf_counter()

    def on_start(self, sim: Simulation, scenario: Scenario) -> None:
        """Draw the d_min spheres and aim the camera; the real-time clock starts here."""
        self._wall_start_s = time.perf_counter()
        self._scenario = scenario
        if not isinstance(sim, ArmSimulation):
            return
        self._cid = sim.client_id
        for obstacle in scenario.obstacles:
            sim.add_marker_sphere(obstacle.center_world, obstacle.curvature_radius_m + scenario.d_min)
        pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=self._cid)
        pb.resetDebugVisualizerCamera(*CAMERA_DISTANCE_YAW_PITCH, CAMERA_TARGET_WORLD, physicsClientId=self._cid)

    def on_step(self, time_s: float, x_world: NDArray[np.float64], out: PlannerOutput) -> None:
        """Draw this step, then sleep so that the GUI shows the trial in real time."""
        self.update(time_s, x_world, out)
        self.pace(time_s, self._wall_start_s)

    def _line(self, a: NDArray[np.float64], b: NDArray[np.float64], rgb: tuple[float, float, float]) -> None:
        pb.addUserDebugLine(a.tolist(), b.tolist(), rgb, LINE_WIDTH, 0, physicsClientId=self._cid)

    def update(self, t_s: float, x_world: NDArray[np.float64], out: PlannerOutput) -> None:
        """Draw what the planner did this step at x [m]."""
        if self._cid < 0:
            return
        if self._step % TRAIL_EVERY_STEPS == 0:
            if self._last_trail is not None:
                self._line(self._last_trail, x_world, TRAIL_RGB)
            self._last_trail = x_world.copy()
        on_sphere = self._on_sphere(t_s, x_world)
        if out.tangent_world is not None and on_sphere and self._step % TANGENT_EVERY_STEPS == 0:
            self._line(x_world, x_world + TANGENT_LENGTH_M * out.tangent_world, TANGENT_RGB)
        if self._last_mode is not None and out.mode != self._last_mode:
            for axis in np.eye(3):
                self._line(x_world - SWITCH_MARKER_M * axis, x_world + SWITCH_MARKER_M * axis, SWITCH_RGB)
        self._last_mode = out.mode
        self._step += 1

    def _on_sphere(self, t_s: float, x_world: NDArray[np.float64]) -> bool:
        """The EE is on the d_min sphere (within TANGENT_ON_SPHERE_M): the tangent is really followed, not
        the look-ahead approach."""
        scenario = self._scenario
        if scenario is None or any(o.moving for o in scenario.obstacles):    # (the trajectory's d_ee decides)
            return True
        clearance = min(o.surface_distance_m(x_world) for o in scenario.obstacles)
        return bool(abs(clearance - scenario.d_min) <= TANGENT_ON_SPHERE_M)

    @staticmethod
    def pace(t_sim_s: float, wall_start_s: float) -> None:
        """Sleep so that the GUI shows the trial in real time (the GUI path only)."""
        ahead = wall_start_s + t_sim_s - time.perf_counter()
        if ahead > 0.0:
            time.sleep(ahead)
