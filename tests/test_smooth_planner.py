"""boundary-following-smooth: the command filter's bounds, the safety override, end to end."""

from __future__ import annotations

import numpy as np
import pytest

from armbug import run_trial, seed_scenario
from armbug.core.errors import InputError
from armbug.core.obstacles import PointObstacle
from armbug.planners import Planner, make_planner
from armbug.planners.base import Mode

D_MIN_M = 0.2
DT_S = 1.0 / 240.0


def _planner(**params: float) -> Planner:
    return make_planner("boundary-following-smooth", np.array([0.0, 1.0, 0.0]), D_MIN_M, dict(params))


def test_start_from_rest_is_continuous_and_acceleration_capped() -> None:
    planner = _planner(max_accel=2.0)
    planner.reset(np.random.default_rng(0))
    x = np.array([0.0, 0.0, 0.0])
    v_prev = np.zeros(3)
    speeds = []
    for _ in range(240):
        v = planner.plan(x, []).v_des_world
        assert np.linalg.norm(v - v_prev) / DT_S <= 2.0 + 1e-9
        v_prev = v
        speeds.append(float(np.linalg.norm(v)))
        x = x + v * DT_S
    assert speeds[0] < 0.3 * 0.1                   # the parent jumps to the cap at once
    assert speeds[-1] == pytest.approx(0.3, rel=1e-3)   # ... the filter gets there within 1 s


def test_inside_the_boundary_the_outward_speed_is_not_delayed() -> None:
    planner = _planner()
    planner.reset(np.random.default_rng(0))
    obstacle = PointObstacle(np.array([0.0, 0.5, 0.0]))
    x = np.array([0.0, 0.5 - D_MIN_M + 0.02, 0.0])     # 2 cm inside d_min, the goal behind the obstacle
    out = planner.plan(x, [obstacle])
    raw = make_planner("boundary-following", planner.goal_world, D_MIN_M)
    raw_out = raw.plan(x, [obstacle])
    n = -np.array([0.0, 1.0, 0.0])                     # outward normal at x
    assert out.mode == raw_out.mode == Mode.FOLLOW_BOUNDARY
    assert float(out.v_des_world @ n) >= float(raw_out.v_des_world @ n) - 1e-12 > 0.0


@pytest.mark.parametrize("name, value", [("smoothing_bandwidth", 0.0), ("max_accel", 0.0),
                                         ("smoothing_bandwidth", 1000.0)])
def test_bad_filter_parameters_are_bad_input(name: str, value: float) -> None:
    with pytest.raises(InputError, match=name):
        _planner(**{name: value})


def test_smooth_costs_less_and_keeps_d_min() -> None:
    """Kinematic sim (perfect tracking): the executed path is the command's."""
    scenario = seed_scenario(2)
    base = run_trial(scenario, planner="boundary-following", sim="kinematic").metrics
    smooth = run_trial(scenario, planner="boundary-following-smooth", sim="kinematic").metrics
    assert smooth["min_clearance_ee"] >= scenario.d_min - 0.005
    assert smooth["jerk_ee"] < 0.1 * base["jerk_ee"]
    assert smooth["effort_accel"] < 0.5 * base["effort_accel"]
    assert smooth["path_ratio"] <= 1.03
