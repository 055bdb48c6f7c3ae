"""How does the PyBullet Husky respond to (forward speed, yaw rate) commands?

    python benchmarks/husky_response.py

Drives the Husky of robots.husky on plane.urdf for 2 s at each command and prints the base's
mean forward speed [m/s] and yaw rate [rad/s]; core.husky's effective wheel radius and track
multiplier are chosen so that achieved = commanded.
"""

from __future__ import annotations

import numpy as np

from armbug.core.obstacles import PointObstacle
from armbug.robots.husky import HuskySimulation

COMMANDS = ((0.5, 0.0), (0.0, 1.0), (0.3, 1.0), (0.5, 2.0))
RUN_S = 2.0
FAR_M = 20.0
"""The one (required) obstacle stands this far away [m]."""


def main() -> None:
    """Print commanded and achieved speed and yaw rate for each command."""
    sim = HuskySimulation([PointObstacle(np.array([FAR_M, FAR_M]))], np.zeros(2), np.array([1.0, 0.0]))
    try:
        for command in COMMANDS:
            p0, t0 = sim.base_pose(), sim.time_s
            turned, yaw = 0.0, p0[2]
            while sim.time_s - t0 < RUN_S:
                sim.step(np.array(command))
                turned += float(np.angle(np.exp(1j * (sim.base_pose()[2] - yaw))))   # unwrapped
                yaw = sim.base_pose()[2]
            p1, dt = sim.base_pose(), sim.time_s - t0
            yaw_rate = turned / dt
            print(f"command v {command[0]:.2f} m/s, w {command[1]:.2f} rad/s -> "
                  f"chord speed {np.hypot(*(p1[:2] - p0[:2])) / dt:.3f} m/s, yaw rate {yaw_rate:.3f} rad/s")
    finally:
        sim.close()


if __name__ == "__main__":
    main()
