"""The self-clearance rows' pair set: the data files' `self_pairs` (robots.self_pairs' analysis).

Independent of the analysis: the pruned pairs are sampled again with other seeds in a fresh
PyBullet client of their own (the URDF loaded here, not armbug's simulation), and must stay
beyond the rows' reach; a hostile `self_pairs` entry is bad input naming the field."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from armbug.control.qp import SELF_INFLUENCE_M, QpController
from armbug.core.errors import InputError
from armbug.core.robot_spec import NAMED_ARMS, _self_pairs, named_robot
from armbug.core.urdf import read_urdf

RESAMPLES = 60
"""Fresh random configurations per pruned pair (the analysis drew 1 500 with seed 0)."""


@pytest.mark.parametrize("name", NAMED_ARMS)
def test_pruned_pairs_never_come_within_the_rows_reach(name: str) -> None:
    from armbug.robots.urdf_files import loadable_urdf

    spec = named_robot(name)
    kept = set(spec.self_row_pairs)
    pruned = [p for p in spec.self_link_pairs if p not in kept]
    assert kept and pruned, "the data file keeps some pairs and prunes some"
    assert kept <= set(spec.self_link_pairs)
    reach_m = spec.self_clearance_m + SELF_INFLUENCE_M
    rng = np.random.default_rng(1000 + len(name))
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)
        nearest = np.inf
        for _ in range(RESAMPLES):
            q = rng.uniform(spec.joint_lower_rad, spec.joint_upper_rad)
            for j, v in zip(spec.joint_indices, q):
                pb.resetJointState(body, j, float(v), physicsClientId=cid)
            for a, b in pruned:
                found = pb.getClosestPoints(body, body, reach_m, a, b, physicsClientId=cid)
                nearest = min([nearest, *[c[8] for c in found]])
        assert nearest >= reach_m
    finally:
        pb.disconnect(physicsClientId=cid)


def test_the_rows_are_on_by_default_for_the_kept_pairs() -> None:
    spec = named_robot("panda")
    assert QpController(spec=spec).self_radius_m() > 0.0
    assert len(spec.self_row_pairs) < len(spec.self_link_pairs)


@pytest.mark.parametrize(("pairs", "problem"), [
    ([["panda_link1", "panda_link2"]], "neighbours"),
    ([["panda_link1", "no_such_link"]], "not a link"),
    ([["panda_link1"]], "two link names"),
])
def test_bad_self_pairs_are_input_errors(pairs: list[list[str]], problem: str) -> None:
    spec = named_robot("panda")
    arm = read_urdf(spec.pybullet_file(), spec.ee_link)
    with pytest.raises(InputError) as err:
        _self_pairs(arm, {"self_pairs": pairs}, spec.link_joint_count)
    assert err.value.field == "self_pairs"
    assert problem in str(err.value)


@pytest.mark.slow
def test_the_qp_keeps_the_wrist_pair_apart_where_it_touched_without_rows() -> None:
    """clutter 2, go-to-goal / qp on the iiwa: without the self rows links 5 and 7 (the wrist pair,
    whose capsules overlap at every posture) touch (-2.6 mm, PyBullet's meshes); with the rows (mesh
    rows screened by the capsules) they keep the arm's 1 cm."""
    from armbug.core.scenario import clutter_scenario
    from armbug.trial import run_trial

    def self_clearance(on: bool) -> float:
        result = run_trial(clutter_scenario(2), planner="go-to-goal", controller="qp", sim="kinematic",
                           controller_params={"arm_clearance": 0.05, "self_collision": on}, max_time=5.0)
        return float(result.metrics["min_self_clearance"])

    assert self_clearance(False) < 0.0
    assert self_clearance(True) >= named_robot("iiwa").self_clearance_m - 1e-3


def test_clear_ik_keeps_the_self_clearance(monkeypatch: pytest.MonkeyPatch) -> None:
    """The Panda's clutter 29: the clear start IK's best candidate had links 5 and the hand 3.9 mm
    apart (the trial then held them there); with the self shortfall counted it keeps 1 cm."""
    from armbug.control.qp import ee_link_clearance_rule
    from armbug.core.scenario import make_scenario
    from armbug.robots import ArmSimulation, ik

    spec = named_robot("panda")
    scenario = make_scenario("clutter", 29, spec)
    ee_m = ee_link_clearance_rule(0.05, scenario.d_min, "mesh", spec)

    def start_self_clearance() -> float:
        rng = np.random.default_rng(np.random.SeedSequence(29).spawn(3)[2])
        sim = ArmSimulation(scenario.obstacles, "kinematic", spec=spec)
        try:
            ik.solve_clear_ik(sim, scenario.target, 0.05, ee_m, rng, "target")     # the trial's order
            q = ik.solve_clear_ik(sim, scenario.start, 0.05, ee_m, rng, "start")
            sim.reset(q)
            return sim.self_clearance_m()
        finally:
            sim.close()

    assert start_self_clearance() >= spec.self_clearance_m
    monkeypatch.setattr(ik, "self_shortfall_m", lambda sim: 0.0)
    assert start_self_clearance() < spec.self_clearance_m
