"""Which arm the Avoider drives: a robot name -> its URDF file, limits and capsule model.

One function (`robot_model`) answers it, so that a robot is data: the Pinocchio model is
built from the URDF path it returns, never from the iiwa's constants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import iiwa
from ..core.capsule_fit import fit_capsules, link_collision_vertices
from ..core.errors import InputError
from ..core.iiwa import RobotSpec
from ..core.proximity import Capsules
from ..core.robot_spec import NAMED_ARMS, named_robot
from ..core.urdf import read_urdf

ROBOT_NAMES = NAMED_ARMS
"""The arms the Avoider knows by name (core/robot_data's)."""


@dataclass(frozen=True, eq=False)
class RobotModel:
    """An arm as data: its URDF file, the frame whose origin is the EE point, its limits, and
    the capsules (per moving link, in the link's URDF frame [m]) its link distances use."""

    name: str
    urdf_path: str
    ee_frame: str
    spec: RobotSpec
    capsules: Capsules


def robot_model(name: str | RobotSpec) -> RobotModel:
    """The arm called `name` (one of ROBOT_NAMES), or any arm's RobotSpec (core.robot_spec.urdf_robot
    for a URDF of your own); InputError naming the choices otherwise. The iiwa's capsules are
    its fitted table (core.iiwa, the PyBullet trial's); another arm's are fitted here round its
    URDF's collision geometry (core.capsule_fit, no PyBullet)."""
    if isinstance(name, str) and name not in ROBOT_NAMES:
        raise InputError("robot", f"unknown robot {name!r}; use one of {list(ROBOT_NAMES)}")
    from ..robots.urdf_files import loadable_urdf

    spec = named_robot(name) if isinstance(name, str) else name
    arm = read_urdf(spec.pybullet_file(), spec.ee_link)
    if spec.name == "iiwa" and not isinstance(name, RobotSpec):
        table = iiwa.FITTED_LINK_CAPSULES_M
        capsules: Capsules = tuple(tuple((np.array(a, dtype=float), np.array(b, dtype=float), float(r))
                                         for a, b, r in link) for link in table)
    else:
        capsules = tuple(tuple(fit_capsules(vertices, 1)) if count > 0 and vertices.size else ()
                         for count, vertices in ((c, link_collision_vertices(arm, spec.link_names[k]))
                                                 for k, c in enumerate(spec.link_joint_count)))
    return RobotModel(name=spec.name, urdf_path=loadable_urdf(spec), ee_frame=spec.ee_link, spec=spec,
                      capsules=capsules)
