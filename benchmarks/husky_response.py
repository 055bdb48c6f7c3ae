"""How does the PyBullet Husky respond to (forward speed, yaw rate) commands?

    python benchmarks/husky_response.py

Drives the Husky of robots.husky on plane.urdf for 2 s at each command and prints the base's
mean forward speed [m/s] and yaw rate [rad/s], open loop (the wheel speeds the command maps to)
and with the twist loop (robots.husky: PI on the measured twist, on by default). core.husky's
effective wheel radius and track multiplier are chosen so that open loop achieved = commanded
for driving straight and turning on the spot; (0.48, 0.9) is a turn while driving that the open
loop misses (unseen wall map 3's approach).
"""

from __future__ import annotations

import numpy as np

from armbug.core.obstacles import PointObstacle
from armbug.robots.husky import HuskySimulation

COMMANDS = ((0.5, 0.0), (0.0, 1.0), (0.3, 1.0), (0.48, 0.9), (0.5, 2.0))
RUN_S = 2.0
STEP_FROM = (0.48, 0.0)
STEP_TO = (0.48, 1.0)
"""The yaw-rate step [m/s, rad/s]: driving straight, then told to turn at 1 rad/s."""
RISE_FRACTION = 1.0 - float(np.exp(-1.0))
"""The lag is the time [s] the measured yaw rate takes to reach this fraction of the step (a
first-order lag's time constant)."""
FAR_M = 20.0
"""The one (required) obstacle stands this far away [m]."""


def respond(command: tuple[float, float], twist_feedback: bool) -> tuple[float, float]:
    """Mean forward (chord) speed [m/s] and yaw rate [rad/s] over RUN_S of `command` from rest."""
    sim = HuskySimulation([PointObstacle(np.array([FAR_M, FAR_M]))], np.zeros(2), np.array([1.0, 0.0]))
    sim.twist_feedback = twist_feedback
    try:
        p0, t0 = sim.base_pose(), sim.time_s
        turned, yaw = 0.0, p0[2]
        while sim.time_s - t0 < RUN_S:
            sim.step(np.array(command))
            turned += float(np.angle(np.exp(1j * (sim.base_pose()[2] - yaw))))   # unwrapped
            yaw = sim.base_pose()[2]
        p1, dt = sim.base_pose(), sim.time_s - t0
        return float(np.hypot(*(p1[:2] - p0[:2])) / dt), turned / dt
    finally:
        sim.close()


def yaw_lag_s(twist_feedback: bool) -> float:
    """Time [s] from the STEP_FROM -> STEP_TO command change until the measured yaw rate has risen
    by RISE_FRACTION of the commanded step (inf: not within RUN_S)."""
    sim = HuskySimulation([PointObstacle(np.array([FAR_M, FAR_M]))], np.zeros(2), np.array([1.0, 0.0]))
    sim.twist_feedback = twist_feedback
    try:
        while sim.time_s < RUN_S / 2.0:
            sim.step(np.array(STEP_FROM))
        t0 = sim.time_s
        while sim.time_s - t0 < RUN_S:
            sim.step(np.array(STEP_TO))
            if sim.measured_twist()[1] >= RISE_FRACTION * (STEP_TO[1] - STEP_FROM[1]):
                return sim.time_s - t0
        return float("inf")
    finally:
        sim.close()


def main() -> None:
    """Print commanded and achieved speed and yaw rate for each command, open loop and closed."""
    for command in COMMANDS:
        for loop in (False, True):
            speed, yaw_rate = respond(command, loop)
            print(f"command v {command[0]:.2f} m/s, w {command[1]:.2f} rad/s, {'twist loop' if loop else 'open loop '}"
                  f" -> chord speed {speed:.3f} m/s, yaw rate {yaw_rate:.3f} rad/s")
    for loop in (False, True):
        print(f"yaw-rate step {STEP_FROM} -> {STEP_TO}, {'twist loop' if loop else 'open loop '}: "
              f"{RISE_FRACTION:.0%} of it after {yaw_lag_s(loop):.3f} s")


if __name__ == "__main__":
    main()
