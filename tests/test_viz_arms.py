"""The viz draws the arm a trial ran (result.json's `robot` object), not always the iiwa."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from armbug.core.robot_spec import named_robot  # noqa: E402
from armbug.core.scenario import make_scenario  # noqa: E402
from armbug.trial import run_trial  # noqa: E402
from armbug.viz.plots_trial import figure_joint_speeds  # noqa: E402
from armbug.viz.records import TrialRecord  # noqa: E402
from armbug.viz.scene import ReplayScene  # noqa: E402


@pytest.mark.parametrize("robot", ["panda", "xarm6"])
def test_replay_scene_and_joint_speeds_follow_the_recorded_arm(robot: str) -> None:
    spec = named_robot(robot)
    scenario = make_scenario("seed", 2, spec)
    result = run_trial(scenario, planner="go-to-goal", sim="kinematic", robot=robot, max_time=0.5)
    record = TrialRecord.from_result(result)
    assert record.arm_spec is spec
    traj = record.trajectory
    with ReplayScene(scenario.obstacles, with_arm=True, floor=False, spec=record.arm_spec) as scene:
        for k in (0, len(traj) // 2, len(traj) - 1):
            scene.set_state(traj.q[k])
            frames = scene.link_frames_world()
            np.testing.assert_allclose(frames[-1], traj.x[k], atol=1e-6)     # the last frame is the EE point
    figure = figure_joint_speeds(record)
    peak = float(figure.axes[0].get_title().rsplit("peak ", 1)[1])
    assert peak == pytest.approx(result.metrics["max_joint_speed_ratio"], abs=1e-3)
    assert len(figure.axes[0].get_lines()) == spec.num_joints + 1               # one per joint and the limit
