"""Issue 9 item 14: the end-effector link keeps min(D, d_min - its reach), not a fixed 2 cm."""

from __future__ import annotations

import os

import numpy as np
import pybullet_data
import pytest

from armbug.control.qp import EE_BODY_MIN_CLEARANCE_M, QpController, QpParams, ee_link_clearance_rule
from armbug.core import iiwa
from armbug.core.obstacles import SphereObstacle
from armbug.core.scenario import Scenario
from armbug.robots.link_capsules import read_stl_vertices
from armbug.trial import run_trial


def test_reach_constants_hold_the_link_geometry() -> None:
    path = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "meshes", "link_7.stl")
    reach = float(np.linalg.norm(read_stl_vertices(path), axis=1).max())
    assert reach <= iiwa.EE_LINK_REACH_MESH_M
    assert reach > iiwa.EE_LINK_REACH_MESH_M - 0.002          # tight, not a loose bound
    assert iiwa.EE_LINK_REACH_CAPSULE_M > iiwa.EE_LINK_REACH_MESH_M


def test_rule_at_the_reported_case() -> None:
    """d_min 0.1, D 0.06: the link keeps 0.1 - reach (mesh: 0.044), not 0.02."""
    ctrl = QpController(QpParams(arm_clearance=0.06, link_model="mesh"))
    got = ctrl.ee_link_clearance_m(0.1)
    assert got == pytest.approx(0.1 - iiwa.EE_LINK_REACH_MESH_M)
    assert ee_link_clearance_rule(0.03, 0.2) == pytest.approx(0.03)         # D is the cap
    assert ee_link_clearance_rule(0.1, 0.05) == pytest.approx(EE_BODY_MIN_CLEARANCE_M)   # the floor
    assert ee_link_clearance_rule(0.01, 0.05) == pytest.approx(0.01)       # D caps the floor too
    assert ee_link_clearance_rule(0.1, 0.015) == pytest.approx(0.015)      # and d_min
    assert ee_link_clearance_rule(0.1, 0.0) == 0.0                         # never negative
    assert QpController(QpParams(ee_link_clearance=0.01)).ee_link_clearance_m(0.1) == 0.01


def test_trial_records_the_ee_link_clearance_and_keeps_it() -> None:
    """An obstacle beside the EE's line on the far side: the EE link is the nearest link and keeps
    the rule's value (with the old fixed 2 cm it came to 0.0437 m here)."""
    start, target = np.array([-0.4, -0.25, 0.6]), np.array([-0.4, 0.25, 0.6])
    obstacle = SphereObstacle(np.array([-0.52, 0.0, 0.6]), radius_m=0.02)
    scenario = Scenario(name="ee-link", seed=0, start=start, target=target, d_min=0.1, obstacles=(obstacle,))
    result = run_trial(scenario, controller="qp", sim="kinematic",
                       controller_params={"arm_clearance": 0.06, "link_model": "mesh"}, max_time=6.0)
    expected = 0.1 - iiwa.EE_LINK_REACH_MESH_M
    assert result.to_dict()["ee_link_clearance"] == pytest.approx(expected)
    assert result.metrics["min_clearance_arm"] >= expected - 1e-4
