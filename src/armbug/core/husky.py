"""Facts about the Clearpath Husky A200 (pybullet_data's husky/husky.urdf), pure numbers.

Speed and turn-rate limits: Clearpath's published maximum speed, 1.0 m/s (Husky product
page / user manual), and the turn rate 2.0 rad/s of Clearpath's own drive configuration
(husky/husky on GitHub, husky_control/config/control.yaml: angular.z.max_velocity 2.0 rad/s,
wheel_separation_multiplier 1.875 for the skid-steer's slip). Geometry measured from the URDF
in PyBullet (axis-aligned bounding boxes of the links after settling on a plane).
"""

from __future__ import annotations

URDF_PATH = "husky/husky.urdf"
WHEEL_JOINTS = (2, 3, 4, 5)
"""front_left, front_right, rear_left, rear_right wheel joints."""
LEFT_WHEELS = (2, 4)
RIGHT_WHEELS = (3, 5)
MAX_SPEED_M_S = 1.0
"""Clearpath's published maximum forward speed [m/s]."""
MAX_YAW_RATE_RAD_S = 2.0
"""Turn-rate limit of Clearpath's drive configuration [rad/s]."""
WHEEL_RADIUS_M = 0.1651
"""Nominal wheel radius (330 mm tyres) [m]."""
EFFECTIVE_WHEEL_RADIUS_M = 0.1767
"""The radius that the PyBullet Husky's wheels roll with on plane.urdf [m]: 0.5 m/s commanded
with the nominal radius gave 0.535 m/s (2 s straight run, benchmarks/husky_response.py)."""
WHEEL_TRACK_M = 0.5708
"""Distance between the left and right wheel centres in the URDF [m]."""
SKID_TRACK_MULTIPLIER = 1.875
"""Effective track / geometric track of the real skid-steer (Clearpath's wheel_separation_multiplier)."""
PYBULLET_TRACK_MULTIPLIER = 2.88
"""The same for the PyBullet Husky on plane.urdf: with 1.875 a commanded 1 rad/s turned it at
0.70 rad/s (benchmarks/husky_response.py), so the wheels are driven as for a 2.88 x 0.5708 m track."""
HALF_LENGTH_M = 0.505
"""Half the footprint's length along x (bumper to bumper) [m] ..."""
HALF_WIDTH_M = 0.346
"""... and half its width along y (outer wheel faces) [m]: circumscribed radius ~0.61 m."""
WHEEL_MOTOR_FORCE_N_M = 50.0
"""Torque limit of each wheel's PyBullet velocity motor [N m]."""
REFERENCE_AHEAD_M = 0.25
"""The planner's reference point x lies this far ahead of the base (the axle midpoint's
projection) along the heading [m]: feedback linearisation needs it off the axle."""
PLANNER_SPEED_M_S = 0.5
"""Default speed cap of the reference point for the wheeled robots [m/s]: at this speed a
sideways command needs PLANNER_SPEED_M_S / REFERENCE_AHEAD_M = 2 rad/s, the turn-rate limit."""
TRACKING_MARGIN_M = 0.02
"""The PyBullet Husky's controlled point lags its commanded velocity: open loop a yaw-rate step
took 0.45 s to reach 63 % (benchmarks/husky_response.py) and a turn while driving overshot
(commanded 0.47 m/s, -0.76 rad/s -> 0.65 m/s, -0.93 rad/s), ~1.5-2.6 cm inside d_min past the
planner's barrier (rate 10/s). robots.husky's twist loop cuts the lag to 0.09 s (~ the barrier's
0.1 s); the planner still plans with d_min + this [m] for `--sim dynamic` (boundary following's
`clearance_margin`) for what remains; the kinematic unicycle tracks exactly and needs none."""
