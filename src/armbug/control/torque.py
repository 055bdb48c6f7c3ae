"""Computed-torque (inverse-dynamics) tracking of the IK controller's joint-velocity command.

The velocity controller (dls or qp) says how the joints should move this step, qd_cmd
[rad/s]. That becomes a reference -- q_ref integrated from qd_cmd, qd_ref = qd_cmd,
qdd_ref the finite difference of qd_cmd -- tracked by

    tau = M(q) (qdd_ref + K_d (qd_ref - qd) + K_p (q_ref - q)) + C(q, qd) qd + g(q)   [N m]

with K_p = omega^2 and K_d = 2 zeta omega: the error dynamics e'' + K_d e' + K_p e = 0 of a
critically damped (zeta = 1) second-order system with bandwidth omega [rad/s] when the model
is exact. Torques saturate at the joint torque limits (iiwa 14 R820 datasheet) and the
saturated steps are counted.

PyBullet DOES apply the URDF's joint damping (0.5 N m s/rad) in TORQUE_CONTROL, explicitly:
-b qd with the velocity at the start of the step. On joint 7 (inertia ~0.001 kg m^2 about its
axis) b dt / I ~ 2.1 > 2 at 240 Hz, so left alone that explicit damping makes the joint
oscillate with growing amplitude under any PD. The law therefore adds b qd (the measured qd):
it cancels PyBullet's damping exactly (measured: a damped arm so driven moves as the undamped
one to 1e-14 rad over 1 s, tests/test_torque_actuation.py), and the recorded torque includes
what the motors spend against the damping.

Gains: omega = 20 rad/s, zeta = 1 give K_p = 400 1/s^2 and K_d = 40 1/s (acceleration gains:
M(q) scales them to torques).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from ..core.errors import InputError

FloatArray = npt.NDArray[np.float64]

BANDWIDTH_RAD_S = 20.0
"""omega: the tracking loop's natural frequency [rad/s] (~3 Hz, a tenth of the 240 Hz rate
over 2 pi: the discrete loop stays close to the continuous design)."""
DAMPING_RATIO = 1.0
"""zeta: critically damped, no overshoot of the reference."""


class DynamicsModel(Protocol):
    """What the torque law needs of a rigid-body model (armbug.robots.dynamics.ArmDynamics)."""

    def mass_matrix(self, q_rad: FloatArray) -> FloatArray:
        """M(q), (n, n) [kg m^2]."""
        ...

    def bias_torque(self, q_rad: FloatArray, qd_rad_s: FloatArray) -> FloatArray:
        """C(q, qd) qd + g(q), (n,) [N m]."""
        ...


@dataclass(frozen=True)
class TorqueGains:
    """omega [rad/s] and zeta of the critically damped tracking loop; K_p, K_d derived."""

    bandwidth_rad_s: float = BANDWIDTH_RAD_S
    damping_ratio: float = DAMPING_RATIO

    def __post_init__(self) -> None:
        for name in ("bandwidth_rad_s", "damping_ratio"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise InputError(f"torque.{name}", f"must be a finite number > 0, got {value!r}")

    @property
    def kp_1_s2(self) -> float:
        """K_p = omega^2 [1/s^2]."""
        return self.bandwidth_rad_s ** 2

    @property
    def kd_1_s(self) -> float:
        """K_d = 2 zeta omega [1/s]."""
        return 2.0 * self.damping_ratio * self.bandwidth_rad_s


class JointReference:
    """The joint reference state (q_ref [rad], qd_ref [rad/s]) driven by the stream of
    joint-velocity commands, one per step, integrated like the simulation integrates the arm
    (semi-implicit Euler): `command` sets this step's reference acceleration
    qdd_ref = (qd_cmd - qd_ref) / dt, `advance` then moves the reference by one step, so that
    qd_ref = qd_cmd and q_ref += qd_cmd dt."""

    def __init__(self, q_start_rad: FloatArray, timestep_s: float) -> None:
        self.q_rad = np.array(q_start_rad, dtype=float)
        self.qd_rad_s = np.zeros_like(self.q_rad)
        self.qdd_rad_s2 = np.zeros_like(self.q_rad)
        self.timestep_s = float(timestep_s)

    def command(self, qd_cmd_rad_s: FloatArray) -> None:
        """This step's velocity command [rad/s]: the reference reaches it by the step's end."""
        self.qdd_rad_s2 = (np.asarray(qd_cmd_rad_s, dtype=float) - self.qd_rad_s) / self.timestep_s

    def advance(self) -> None:
        """The step has been taken: qd_ref += qdd_ref dt, then q_ref += qd_ref dt."""
        self.qd_rad_s = self.qd_rad_s + self.qdd_rad_s2 * self.timestep_s
        self.q_rad = self.q_rad + self.qd_rad_s * self.timestep_s


@dataclass
class TorqueCommand:
    """This step's joint torques [N m] and whether any joint hit its limit."""

    tau_n_m: FloatArray
    saturated: bool


class ComputedTorqueController:
    """tau = M (qdd_ref + K_d e_dot + K_p e) + C qd + g + b qd, clipped at the torque limits
    (b: the joint damping [N m s/rad] the simulation applies, default none)."""

    def __init__(self, dynamics: DynamicsModel, torque_limit_n_m: FloatArray,
                 gains: TorqueGains | None = None, joint_damping_n_m_s: FloatArray | None = None) -> None:
        self.dynamics = dynamics
        self.torque_limit_n_m = np.asarray(torque_limit_n_m, dtype=float)
        self.gains = TorqueGains() if gains is None else gains
        self.joint_damping_n_m_s = (np.zeros_like(self.torque_limit_n_m) if joint_damping_n_m_s is None
                                    else np.asarray(joint_damping_n_m_s, dtype=float))
        self.saturated_steps = 0

    def compute(self, q_rad: FloatArray, qd_rad_s: FloatArray, ref: JointReference) -> TorqueCommand:
        """The torque for the measured state (q [rad], qd [rad/s]) tracking `ref`."""
        g = self.gains
        accel = ref.qdd_rad_s2 + g.kd_1_s * (ref.qd_rad_s - qd_rad_s) + g.kp_1_s2 * (ref.q_rad - q_rad)
        tau = (self.dynamics.mass_matrix(q_rad) @ accel + self.dynamics.bias_torque(q_rad, qd_rad_s)
               + self.joint_damping_n_m_s * qd_rad_s)
        limit = self.torque_limit_n_m
        saturated = bool(np.any(np.abs(tau) > limit))
        if saturated:
            tau = np.clip(tau, -limit, limit)
            self.saturated_steps += 1
        return TorqueCommand(tau, saturated)
