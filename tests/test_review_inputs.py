"""Review fixes: noisy sensing in the plane, bad obstacles and bad gym actions as InputError."""

from __future__ import annotations

import numpy as np
import pytest

from armbug import Box, InputError, Point, Sphere, run_trial
from armbug.core.scenario import make_scenario
from armbug.core.sensing import NoisySensor

NOISE_M = 0.005
"""The sensing noise std dev of the sweep that crashed [m]."""
TIMESTEP_S = 1.0 / 240.0
SHORT_TRIAL_S = 1.0
"""A point trial's simulated time [s]: enough for hundreds of noisy steps."""


def test_noisy_sensing_in_the_plane_gives_planar_estimates() -> None:
    scenario = make_scenario("seed-2d", 0)
    sensor = NoisySensor(NOISE_M, np.random.default_rng(0), TIMESTEP_S)
    x_world = np.asarray(scenario.start, dtype=float)
    for _ in range(50):
        x_est, obstacles_est = sensor.sense(x_world, scenario.obstacles)
    assert x_est.shape == (2,)
    assert np.linalg.norm(x_est - x_world) < 5 * NOISE_M          # the filter's estimate, not a stray draw
    for est, true in zip(obstacles_est, scenario.obstacles):
        assert est.center_world.shape == (2,)
        assert np.linalg.norm(est.center_world - true.center_world) < 5 * NOISE_M


def test_a_noisy_planar_trial_runs() -> None:
    result = run_trial(make_scenario("seed-2d", 0), planner="boundary-following", sim="point", noise=NOISE_M,
                       max_time=SHORT_TRIAL_S)
    assert result.status in {"reached", "timeout"}
    assert result.metrics["path_length"] > 0.0


def test_obstacle_centres_from_lists_are_arrays() -> None:
    from_list = Sphere([0.5, 0.0, 0.5], radius_m=0.1)
    from_array = Sphere(np.array([0.5, 0.0, 0.5]), radius_m=0.1)
    x_world = np.array([0.5, 0.3, 0.5])
    assert from_list.center_world.dtype == np.float64
    assert from_list.surface_distance_m(x_world) == from_array.surface_distance_m(x_world) == pytest.approx(0.2)


@pytest.mark.parametrize("make, field", [
    (lambda: Sphere([0.5, 0.0, 0.5], 0.1), "velocity_world"),             # the radius given positionally
    (lambda: Sphere([0.5, np.nan, 0.5], radius_m=0.1), "center_world"),
    (lambda: Box([0.5, 0.0, 0.5, 1.0]), "center_world"),
    (lambda: Point("here"), "center_world"),
    (lambda: Sphere([0.5, 0.0, 0.5], [0.0, np.inf, 0.0]), "velocity_world"),
])
def test_bad_obstacles_name_the_field(make: object, field: str) -> None:
    with pytest.raises(InputError) as err:
        make()  # type: ignore[operator]
    assert err.value.field == field


def test_avoider_obstacles_that_are_not_a_sequence() -> None:
    pytest.importorskip("pinocchio")
    from armbug import Avoider

    avoider = Avoider(controller="dls")
    with pytest.raises(InputError) as err:
        avoider.reset([0.5, 0.3, 0.5], 5, np.zeros(avoider.num_joints))  # type: ignore[arg-type]
    assert err.value.field == "obstacles"


@pytest.mark.parametrize("action", [np.zeros(2), np.full(3, np.nan), "fast", np.zeros((1, 3))])
def test_gym_bad_action_names_the_action(action: object) -> None:
    pytest.importorskip("gymnasium")
    pytest.importorskip("pinocchio")
    import armbug.gym

    env = armbug.gym.ReachEnv(suite="seed", seed=1, controller="dls", max_time=SHORT_TRIAL_S)
    env.reset()
    with pytest.raises(InputError) as err:
        env.step(action)
    assert err.value.field == "action"


def test_gym_moving_suite_obstacles_move() -> None:
    pytest.importorskip("gymnasium")
    pytest.importorskip("pinocchio")
    import armbug.gym

    seed, steps = 3, 48
    env = armbug.gym.ReachEnv(suite="workcell-moving", seed=seed, controller="qp", max_time=SHORT_TRIAL_S)
    obs0, _ = env.reset()
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(3))
    scenario = make_scenario("workcell-moving", seed)
    t_s = steps * env.dt
    moved = [o for o in scenario.obstacles if o.moving]
    assert moved                                                         # the suite has a mover
    expected = [o.at_time(t_s) for o in scenario.obstacles]             # pure: the scenario's own motion
    x_world = obs["ee_position"]
    nearest = min(expected, key=lambda o: o.surface_distance_m(x_world))
    np.testing.assert_allclose(obs["to_obstacle"], nearest.closest_point_world(x_world) - x_world, atol=1e-9)
    # The Avoider holds the last observation's obstacles (at t): the next command's (the env observes
    # after each move, and the command of step k reuses the observation of step k - 1).
    for env_obstacle, want in zip(env.avoider.obstacles, expected):
        np.testing.assert_allclose(env_obstacle.center_world, want.center_world, atol=1e-9)
