"""armbug/Reach-v0: Gymnasium's own checker, reproducible seeded resets, a planner baseline."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pinocchio")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import armbug.gym  # noqa: E402
from armbug.core.errors import InputError  # noqa: E402


@pytest.mark.parametrize("action", ["ee_velocity", "joint_velocity"])
def test_check_env_passes(action: str) -> None:
    env = gymnasium.make(armbug.gym.ENV_ID, action=action, max_time=1.0)
    check_env(env.unwrapped, skip_render_check=True)


def test_seeded_resets_are_reproducible() -> None:
    env = gymnasium.make(armbug.gym.ENV_ID, suite="clutter", max_time=1.0)
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=5)
        for _ in range(20):
            obs, reward, *_ = env.step(np.array([0.0, 0.2, -0.1]))
        runs.append((info["scenario_seed"], obs, reward))
    assert runs[0][0] == runs[1][0]
    for key in runs[0][1]:
        np.testing.assert_array_equal(runs[0][1][key], runs[1][1][key])
    assert runs[0][2] == runs[1][2]
    other, _ = env.reset(seed=6)
    assert not np.array_equal(other["target"], runs[0][1]["target"])


@pytest.mark.slow
def test_planner_policy_reaches_through_env_step() -> None:
    env = gymnasium.make(armbug.gym.ENV_ID, suite="seed")
    policy = armbug.gym.PlannerPolicy("boundary-following", d_min=env.unwrapped.d_min)
    for seed in (11, 12):
        obs, info = env.reset(seed=seed)
        total = 0.0
        terminated = truncated = False
        while not (terminated or truncated):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += reward
        assert info["status"] == "reached" and terminated and not truncated
        assert info["arm_clearance"] > 0.0 and info["ee_clearance"] > 0.19
        assert total > armbug.gym.reach.REACHED_BONUS                   # the approach's reward, and the bonus


@pytest.mark.parametrize("robot", ["panda", "xarm6"])
def test_another_arm_is_a_name(robot: str) -> None:
    """robot="panda" / "xarm6": the arm's joint count and limits bound the spaces, the scenario is the
    suite's in that arm's workspace, and a planner's steps approach its target."""
    from armbug.core.robot_spec import named_robot
    from armbug.core.scenario import make_scenario

    spec = named_robot(robot)
    env = gymnasium.make(armbug.gym.ENV_ID, robot=robot, suite="seed", max_time=1.0)
    space = env.observation_space["q"]
    assert space.shape == (spec.num_joints,)
    np.testing.assert_array_equal(space.high, spec.joint_upper_rad)
    obs, info = env.reset(seed=3)
    np.testing.assert_allclose(obs["target"], make_scenario("seed", info["scenario_seed"], spec).target)
    policy = armbug.gym.PlannerPolicy("boundary-following", d_min=env.unwrapped.d_min)
    first = float(np.linalg.norm(obs["ee_position"] - obs["target"]))
    for _ in range(120):
        obs, *_ = env.step(policy(obs))
        assert np.all(obs["q"] >= spec.joint_lower_rad - 1e-9) and np.all(obs["q"] <= spec.joint_upper_rad + 1e-9)
    assert float(np.linalg.norm(obs["ee_position"] - obs["target"])) < first - 0.05


def test_bad_options_raise_input_error() -> None:
    for kwargs, field in (({"action": "torque"}, "action"), ({"suite": "nope"}, "suite"), ({"robot": "ur5"}, "robot"),
                          ({"max_time": 0.0}, "max_time"), ({"controller": "nope"}, "controller")):
        with pytest.raises(InputError) as err:
            armbug.gym.ReachEnv(**kwargs)  # type: ignore[arg-type]
        assert err.value.field == field
    with pytest.raises(InputError):
        armbug.gym.PlannerPolicy("nope")


@pytest.mark.parametrize("suite", ["seed", "workcell-moving"])
def test_env_step_computes_the_kinematics_once(suite: str, count_kinematics, monkeypatch) -> None:
    """One env.step runs Pinocchio's kinematics once (the command reuses the last observation's),
    also when the obstacles move; the observation is the Avoider's at the new q."""
    env = armbug.gym.ReachEnv(suite=suite, seed=2, max_time=1.0)
    env.reset()
    av = env.avoider
    calls = count_kinematics(av)
    for k in range(1, 4):
        obs, *_ = env.step(np.array([0.0, 0.1, 0.0]))
        assert len(calls) == k
    monkeypatch.undo()
    x, _, _ = av.observe(obs["q"])
    np.testing.assert_array_equal(obs["ee_position"], x)
