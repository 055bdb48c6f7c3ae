"""Noisy sensing: the alpha filter's noise reduction, no lag on a commanded motion, determinism."""

from __future__ import annotations

import numpy as np

from armbug import run_trial, seed_scenario
from armbug.core.obstacles import PointObstacle
from armbug.core.sensing import FILTER_TIME_S, NoisySensor

DT = 1.0 / 240.0


def test_filter_cuts_white_noise_by_the_alpha_filter_factor():
    sigma = 0.01
    sensor = NoisySensor(sigma, np.random.default_rng(0), DT)
    obstacle = [PointObstacle(np.array([0.1, 0.2, 0.3]))]
    xs, cs = [], []
    for _ in range(20000):
        x, obs = sensor.sense(np.zeros(3), obstacle)
        sensor.predict(np.zeros(3))
        xs.append(x)
        cs.append(obs[0].center_world.copy())
    alpha = DT / FILTER_TIME_S
    expected = sigma * np.sqrt(alpha / (2.0 - alpha))       # stationary std of an EMA of white noise
    np.testing.assert_allclose(np.std(xs[1000:], axis=0), expected, rtol=0.1)
    np.testing.assert_allclose(np.mean(cs[1000:], axis=0), [0.1, 0.2, 0.3], atol=1e-3)
    assert expected < 0.25 * sigma


def test_commanded_motion_is_predicted_not_lagged():
    sensor = NoisySensor(1e-9, np.random.default_rng(1), DT)
    v = np.array([0.3, 0.0, 0.0])
    x = np.zeros(3)
    for _ in range(500):
        est, _ = sensor.sense(x, [])
        sensor.predict(v)
        x = x + v * DT
    np.testing.assert_allclose(est, x - v * DT, atol=1e-6)       # the estimate of this step's x


def test_raw_measurements_when_the_filter_is_off():
    sigma = 0.01
    sensor = NoisySensor(sigma, np.random.default_rng(2), DT, filter_time_s=0.0)
    xs = np.array([sensor.sense(np.zeros(3), [])[0] for _ in range(4000)])
    # The full sigma (the 50 ms filter would cut it to ~0.2 sigma) and no step-to-step correlation
    # (the filter's would be 1 - alpha ~ 0.92).
    np.testing.assert_allclose(np.std(xs, axis=0), sigma, rtol=0.1)
    np.testing.assert_allclose(np.mean(xs, axis=0), 0.0, atol=5 * sigma / np.sqrt(len(xs)))
    for axis in range(3):
        assert abs(np.corrcoef(xs[:-1, axis], xs[1:, axis])[0, 1]) < 0.1


def test_boundary_following_copes_with_10_mm_noise():
    """sigma = 10 mm on EE and obstacle: still reaches, two mode switches, EE within 1 cm of d_min."""
    for seed in (0, 1, 2):
        result = run_trial(seed_scenario(seed), sim="kinematic", noise=0.01)
        assert result.status == "reached"
        assert result.metrics["mode_switches"] == 2          # one following episode: no chatter
        assert result.metrics["min_clearance_ee"] >= 0.19
