"""Shared fixtures: one kinematic PyBullet arm per test session (closed at the end)."""

from __future__ import annotations

import pytest

from armbug import robot
from armbug.sim import ArmSimulation


@pytest.fixture(scope="session")
def kin_sim():
    """A kinematic ArmSimulation without obstacles, at home; closed after the session.

    Tests that move the arm must not rely on where a previous test left it (call `reset`)."""
    sim = ArmSimulation([], mode="kinematic")
    yield sim
    sim.close()


@pytest.fixture
def home_sim(kin_sim):
    """The session arm reset to the home configuration."""
    kin_sim.reset(robot.HOME_Q_RAD)
    return kin_sim

