"""Shared fixtures: one kinematic PyBullet arm per test session (closed at the end).

Hypothesis runs derandomized by default (the same examples every run: CI is reproducible);
`HYPOTHESIS_PROFILE=explore` draws fresh examples each run.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from armbug.core import iiwa
from armbug.robots import ArmSimulation

settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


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
    kin_sim.reset(iiwa.HOME_Q_RAD)
    return kin_sim


@pytest.fixture
def count_kinematics(monkeypatch):
    """count_kinematics(avoider) -> a list that grows by one at each of that Avoider's Pinocchio
    kinematics updates (computeJointJacobians); the counter is removed after the test or by
    `monkeypatch.undo()`."""
    def install(avoider):
        calls: list[str] = []
        pin = avoider.arm._pin

        class Counting:
            def __getattr__(self, name: str) -> object:
                if name == "computeJointJacobians":
                    calls.append(name)
                return getattr(pin, name)

        monkeypatch.setattr(avoider.arm, "_pin", Counting())
        return calls

    return install
