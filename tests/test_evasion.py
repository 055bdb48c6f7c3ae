"""The QP's evading step (control.evasion): the moving obstacles' rows have a slack of their own,
the static rows never give way beyond sigma_max; and a pinch (a moving obstacle pressing a link
towards static ones) is a protective stop, not a collision."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

import armbug.control.qp as qp
from armbug.control.evasion import EvadingQp
from armbug.control.solvers import make_qp_solver
from armbug.control.swept import SWEPT_HORIZON_S
from armbug.core.scenario import make_scenario
from armbug.trial import run_trial

SLACK_MAX_M_S = 0.05
EVADE_MAX_M_S = 1.0
ARM_CLEARANCE_M = 0.05
TOLERANCE_M = 0.01
"""The issue's bar: every link >= clearance - 1 cm."""


def _least_moving_violation(g, h, moving, lower, upper):
    """linprog: the least sigma_moving [m/s] with the static rows within SLACK_MAX_M_S, in the box."""
    m, n = g.shape
    a = np.hstack([g, -(~moving)[:, None].astype(float), -moving[:, None].astype(float)])
    bounds = [*zip(lower, upper), (0.0, SLACK_MAX_M_S), (0.0, EVADE_MAX_M_S)]
    found = linprog(np.r_[np.zeros(n + 1), 1.0], A_ub=a, b_ub=h, bounds=bounds)
    return found.fun if found.success else None


def test_the_evading_step_relaxes_only_the_moving_obstacles_rows():
    rng = np.random.default_rng(26)
    evading = EvadingQp(7, make_qp_solver("daqp"), qp.SLACK_WEIGHT)
    solved = 0
    for _ in range(30):
        jac = rng.normal(0.0, 0.5, (3, 7))
        p_qd = jac.T @ jac + qp.REGULARISATION * np.eye(7)
        q_qd = -jac.T @ rng.normal(0.0, 0.3, 3)
        g, h = rng.normal(0.0, 0.4, (12, 7)), rng.normal(-0.3, 0.4, 12)
        moving = rng.random(12) < 0.4
        lower, upper = -rng.uniform(0.5, 1.5, 7), rng.uniform(0.5, 1.5, 7)
        qd, slack = evading.solve(p_qd, q_qd, g, h, moving, lower, upper, SLACK_MAX_M_S, EVADE_MAX_M_S)
        least = _least_moving_violation(g, h, moving, lower, upper)
        assert (qd is None) == (least is None)
        if qd is None:
            continue
        solved += 1
        violation = g @ qd - h
        assert np.all(violation[~moving] <= SLACK_MAX_M_S + 1e-6)          # static rows: never beyond sigma_max
        assert np.all(qd >= lower - 1e-9) and np.all(qd <= upper + 1e-9)
        assert max(0.0, float(np.max(violation[moving], initial=0.0))) <= slack + 1e-6
        assert slack <= least + 0.02                                      # about the least violation there is
    assert solved >= 10


def _pinch_trial(swept_horizon_s: float = 0.0):
    return run_trial(make_scenario("workcell-moving", 13), planner="go-to-goal", sim="kinematic", controller="qp",
                     controller_params={"arm_clearance": ARM_CLEARANCE_M, "swept_horizon": swept_horizon_s},
                     max_time=6.0)


def test_a_link_pinched_between_a_moving_and_static_obstacles_stops_before_a_touch(monkeypatch):
    """workcell-moving 13 without the swept rows (control.swept): the crosser sweeps the forearm
    towards two static boxes. The arm stops (stopped_safe, every link clear); evading on instead,
    with the static rows kept, ends in a collision with the moving sphere."""
    stopped = _pinch_trial()
    assert stopped.status == "stopped_safe"
    assert stopped.metrics["safe_stop_reason"] == qp.PINCH_REASON
    assert stopped.metrics["min_clearance_arm"] >= ARM_CLEARANCE_M - TOLERANCE_M
    assert not np.any(stopped.trajectory.qd[-1])
    monkeypatch.setattr(qp.QpController, "_pinched", lambda self, *args: False)
    evading = _pinch_trial()
    assert evading.status == "collision"


def test_the_swept_rows_get_the_link_out_of_the_corridor_before_the_pinch():
    """The same trial with the swept rows on (the default horizon): the forearm leaves the crosser's
    corridor before it comes, so there is no pinch: no protective stop, no evading step, every link
    >= clearance - 1 cm at the true positions. (Without the rows: the stop above.)"""
    swept = _pinch_trial(SWEPT_HORIZON_S)
    assert swept.status == "timeout"                    # go-to-goal holds at the boxes: no stop, no touch
    assert swept.metrics["safe_stops"] == 0 and swept.metrics["evasions"] == 0
    assert swept.metrics["min_clearance_arm"] >= ARM_CLEARANCE_M - TOLERANCE_M
