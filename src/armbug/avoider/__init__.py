"""armbug in your own control loop: `Avoider`, the planners and the whole-arm controller
stepped from the caller's loop, on Pinocchio + coal + daqp (no PyBullet, no matplotlib).

A layer of its own between the trial set-up and robots | control | planners: the PyBullet
trial may drive the arm through it, and nothing below imports it.
"""

from __future__ import annotations

from .avoider import Avoider, AvoiderOutput
from .command import arm_command
from .robot_model import ROBOT_NAMES, RobotModel, robot_model
from .rules import StopRules, plan_step

__all__ = ["ROBOT_NAMES", "Avoider", "AvoiderOutput", "RobotModel", "StopRules", "arm_command", "plan_step",
           "robot_model"]
