"""Robots behind the one `Simulation` protocol: the PyBullet iiwa and the ideal point."""

from __future__ import annotations

from ..core.config import SIM_MODES
from ..core.proximity import LinkProximity
from .base import POINT_BODY_RADIUS_M, TIMESTEP_S, Simulation, contact_distance_m
from .iiwa import ArmSimulation
from .point import PointSimulation

__all__ = ["POINT_BODY_RADIUS_M", "SIM_MODES", "TIMESTEP_S", "ArmSimulation", "LinkProximity",
           "PointSimulation", "Simulation", "contact_distance_m"]
