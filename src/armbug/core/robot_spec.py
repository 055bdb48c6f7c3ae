"""A serial arm as data: `RobotSpec` (joint limits, speed and torque limits, home posture, the
URDF and its end-effector link, the workspace the suites are drawn in), pure numbers.

Named arms (`iiwa`, `panda`, `xarm6`) are TOML files in core/robot_data/ (`named_robot`); any
other serial arm comes from its URDF and a link name (`urdf_robot`). A fourth named arm is one
more data file (docs/design/add-robot.md).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InputError
from .urdf import UrdfArm, read_urdf

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DATA_DIR = os.path.join(os.path.dirname(__file__), "robot_data")
"""Where the named arms' TOML descriptions live."""
NAMED_ARMS = tuple(sorted(os.path.splitext(f)[0] for f in os.listdir(DATA_DIR) if f.endswith(".toml")))
"""The arms with a data file (`--robot NAME`): every core/robot_data/NAME.toml, so a fourth arm is
one more file (docs/design/add-robot.md)."""
SELF_CLEARANCE_M = 0.01
"""Non-adjacent links keep at least this apart [m] unless the arm's data says otherwise."""
SELF_PAIR_MIN_BODIES = 2
"""Two links are checked against each other when their counts of moving joints differ by this or more."""
NO_EFFORT_MOTOR_FORCE_N_M = 300.0
"""Force of the dynamic simulation's velocity motors [N m] on an arm whose URDF gives no positive
efforts (the iiwa URDF's value)."""
MAX_SPEED_LIMIT_RAD_S = 100.0
"""A joint speed limit above this [rad/s] is not a real arm's."""


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """A serial arm's joint limits and reference facts, all arrays of shape (num_joints,).

    Link indices are PyBullet's (-1 the root, k the child of the URDF's k-th joint in its tree
    order: core.urdf)."""

    name: str
    joint_lower_rad: NDArray[np.float64]
    joint_upper_rad: NDArray[np.float64]
    joint_speed_limit_rad_s: NDArray[np.float64]
    home_q_rad: NDArray[np.float64]
    ee_link_index: int
    joint_torque_limit_n_m: NDArray[np.float64] | None = None
    """Joint torque limits [N m] (None: not torque-actuated)."""
    urdf: str = "kuka_iiwa/model.urdf"
    """As result.json records it: relative to pybullet_data when it comes from there."""
    urdf_file: str = ""
    """The URDF's absolute path ("" : `urdf` inside pybullet_data)."""
    ee_link: str = "lbr_iiwa_link_7"
    joint_indices: tuple[int, ...] = tuple(range(7))
    """PyBullet joint indices of the controlled joints, root to EE."""
    link_joint_count: tuple[int, ...] = tuple(range(1, 8))
    """Per PyBullet link 0..: how many controlled joints, from the first, move it."""
    link_names: tuple[str, ...] = ()
    root_link: str = ""
    """The URDF's root link (PyBullet index -1)."""
    joint_names: tuple[str, ...] = ()
    motor_force_n_m: NDArray[np.float64] | None = None
    """Force of the dynamic simulation's velocity motors [N m] (None: 300 each, the iiwa's URDF)."""
    frozen_joints: tuple[tuple[int, float], ...] = ()
    """Movable joints off the chain (a gripper's fingers): (PyBullet joint index, value held)."""
    shoulder_world_m: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 0.36]))
    reach_m: float = 0.901
    """The EE point's largest distance from the shoulder [m]: the suites scale by it."""
    workspace_yaw_rad: float = 0.0
    """The suites are turned about z by this [rad] for this arm (the iiwa's: 0)."""
    workspace_anchor_m: NDArray[np.float64] | None = None
    """Where the iiwa's shoulder maps to when the suites are drawn for this arm [m] (None: this
    arm's shoulder; a plain URDF's: its shoulder moved up or down so that its sampled EE centroid
    sits as high, relative to its reach, as the iiwa's, `_suite_placement`)."""
    ee_link_reach_mesh_m: float = 0.056
    ee_link_reach_capsule_m: float = 0.062
    tangent: str = "up"
    self_clearance_m: float = SELF_CLEARANCE_M
    self_row_pairs_given: tuple[tuple[int, int], ...] | None = None
    """The non-adjacent pairs that can meet inside the joint limits (the data file's `self_pairs`,
    from robots.self_pairs); None: every non-adjacent pair (`self_row_pairs`)."""
    speed_source: str = ""
    self_pairs_excluded: tuple[tuple[int, int], ...] = ()
    """Non-adjacent pairs left out of every self check: for a plain URDF arm, those whose collision
    hulls touch at the home posture (they touch by design, `capsule_fit.pairs_touching_at`); a
    named arm's data file lists its own `self_pairs` instead."""

    @property
    def num_joints(self) -> int:
        """Number of actuated joints."""
        return int(self.joint_lower_rad.size)

    @property
    def ee_body_links(self) -> tuple[int, ...]:
        """The links rigidly carried by the last joint (the EE link, a hand, its fingers): they
        take the EE link's clearance."""
        n = self.num_joints
        return tuple(k for k, c in enumerate(self.link_joint_count) if c == n)

    @functools.cached_property
    def ee_body_mask(self) -> NDArray[np.bool_]:
        """`mask[link]` is True for the EE body's links (`ee_body_links`); index -1 (the root) is
        False: a lookup cheaper than np.isin on a step's few pairs."""
        mask = np.zeros(len(self.link_joint_count) + 1, dtype=bool)
        mask[list(self.ee_body_links)] = True
        return mask

    @property
    def self_link_pairs(self) -> tuple[tuple[int, int], ...]:
        """The link pairs that must keep `self_clearance_m` apart: every two links (the root -1
        included) with at least one rigid body between them (their counts of moving joints differ
        by 2 or more); neighbours share a joint and touch by design."""
        counts = {-1: 0, **dict(enumerate(self.link_joint_count))}
        links = sorted(counts)
        return tuple((a, b) for i, a in enumerate(links) for b in links[i + 1:]
                     if abs(counts[a] - counts[b]) >= SELF_PAIR_MIN_BODIES and (a, b) not in self.self_pairs_excluded)

    @property
    def self_row_pairs(self) -> tuple[tuple[int, int], ...]:
        """The pairs the QP's self-clearance rows consider: the data file's `self_pairs` (the pairs
        that can meet), else every non-adjacent pair (`self_link_pairs`)."""
        return self.self_link_pairs if self.self_row_pairs_given is None else self.self_row_pairs_given

    @property
    def moving_links(self) -> tuple[int, ...]:
        """Links some controlled joint moves."""
        return tuple(k for k, c in enumerate(self.link_joint_count) if c > 0)

    def pybullet_file(self) -> str:
        """The URDF's absolute path."""
        if self.urdf_file:
            return self.urdf_file
        return os.path.join(pybullet_data_dir(), self.urdf)

    def record(self) -> dict[str, Any]:
        """result.json's `robot` object."""
        return {"name": self.name, "urdf": self.urdf, "ee_link": self.ee_link, "dof": self.num_joints}


def pybullet_data_dir() -> str:
    """pybullet_data's folder, found without importing the package (the core imports no simulation
    package; pybullet_data is only data files)."""
    found = importlib.util.find_spec("pybullet_data")
    if found is None or not found.submodule_search_locations:
        raise InputError("robot", "pybullet_data is not installed (it comes with pybullet): pip install pybullet")
    return str(list(found.submodule_search_locations)[0])


def _recorded_urdf(path: str) -> str:
    """`path` relative to pybullet_data when it lies inside it, else as given."""
    base = os.path.abspath(pybullet_data_dir())
    full = os.path.abspath(path)
    return os.path.relpath(full, base) if full.startswith(base + os.sep) else path


def _vector(data: dict[str, Any], key: str, n: int, where: str) -> NDArray[np.float64] | None:
    value = data.get(key)
    if value is None or value == "urdf":
        return None
    array = np.asarray(value, dtype=float)
    if array.shape != (n,) or not np.all(np.isfinite(array)):
        raise InputError(where, f"{key} must be {n} finite numbers, got {value!r}")
    return array


def _from_urdf(arm: UrdfArm, name: str, urdf: str, data: dict[str, Any], speed_limit_rad_s: float | None,
               where: str) -> RobotSpec:
    """The spec of `arm` with the facts in `data` (a named arm's TOML, or {} for a plain URDF)."""
    chain = [arm.joints[k] for k in arm.chain]
    n = len(chain)
    lower = np.array([j.lower for j in chain])
    upper = np.array([j.upper for j in chain])
    limits = data.get("limits", {})
    sheet_lower, sheet_upper = _vector(limits, "lower_rad", n, where), _vector(limits, "upper_rad", n, where)
    if sheet_lower is not None:
        lower = np.maximum(lower, sheet_lower)                     # the stricter of datasheet and URDF
    if sheet_upper is not None:
        upper = np.minimum(upper, sheet_upper)
    speed = _vector(limits, "speed_rad_s", n, where)
    if speed is None and (deg := _vector(limits, "speed_deg_s", n, where)) is not None:
        speed = np.deg2rad(deg)
    if speed is None and speed_limit_rad_s is not None:
        speed = np.full(n, float(speed_limit_rad_s))
    if speed is None:
        speed = np.array([j.velocity for j in chain])
        missing = [j.name for j in chain if not (math.isfinite(j.velocity) and j.velocity > 0.0)]
        if missing:
            raise InputError("urdf", f"joint {missing[0]!r} has no velocity limit in {arm.path}; give --speed-limit "
                                     "RAD_S")
    if np.any(speed <= 0.0) or np.any(speed > MAX_SPEED_LIMIT_RAD_S):
        raise InputError("speed_limit", f"joint speed limits must be in (0, {MAX_SPEED_LIMIT_RAD_S:g}] rad/s")
    efforts = np.array([j.effort for j in chain])
    torque = _vector(limits, "torque_n_m", n, where)
    if torque is None and np.all(np.isfinite(efforts)) and np.all(efforts > 0.0):
        torque = efforts
    force = limits.get("motor_force", "urdf")
    motor = torque if force == "torque" else (efforts if np.all(np.isfinite(efforts) & (efforts > 0.0)) else None)
    if motor is None:                                   # a URDF with efforts 0 or none (ROS-Industrial's)
        motor = np.full(n, NO_EFFORT_MOTOR_FORCE_N_M)
    home = _vector(data, "home_q_rad", n, where)
    if home is None:
        home = np.clip(np.zeros(n), lower, upper) if np.all(lower <= 0.0) and np.all(upper >= 0.0) \
            else 0.5 * (lower + upper)
    if np.any(home < lower) or np.any(home > upper):
        raise InputError(where, "home_q_rad lies outside the joint limits")
    workspace = data.get("workspace", {})
    shoulder = _vector(workspace, "shoulder_world_m", 3, where)
    if shoulder is None:
        from .urdf import link_frames

        frames = link_frames(arm, home)
        shoulder = frames[arm.chain[1]][1] if n > 2 else frames[arm.chain[0]][1]     # n <= 2: the EE is joint 2's
    reach = workspace.get("reach_m")
    yaw_rad, anchor = math.radians(workspace.get("yaw_deg", 0.0)), None
    if reach is None or not data:
        samples = _sampled_ee_m(arm, lower, upper)                 # (REACH_SAMPLES, 3)
        if reach is None:
            reach = float(np.max(np.linalg.norm(samples - shoulder, axis=1)))
        if not data:                                        # a plain URDF: face and centre the suites
            yaw_rad, anchor = _suite_placement(arm, home, samples, shoulder, float(reach))
    ee_index = arm.link_index(arm.ee_link)
    spec_links = tuple(arm.link_joint_count)
    if not any(arm.collisions.get(name) for name, count in zip(arm.link_names, spec_links) if count > 0):
        raise InputError("urdf", f"{arm.path}: no link the arm's joints move has <collision> or <visual> geometry "
                                 "(the links are kept clear of obstacles by it)")
    reaches = data.get("ee_reach", {})
    if "mesh_m" in reaches and "capsule_m" in reaches:
        mesh_reach, capsule_reach = float(reaches["mesh_m"]), float(reaches["capsule_m"])
    else:
        from .capsule_fit import ee_body_reach_m

        mesh_reach, capsule_reach = ee_body_reach_m(arm, home, spec_links, n)
    frozen = tuple((k, _frozen(arm, k)) for k in arm.frozen)
    self_clearance = float(data.get("self_clearance_m", SELF_CLEARANCE_M))
    excluded: tuple[tuple[int, int], ...] = ()
    if not data:                                            # a plain URDF: its by-design contacts
        from .capsule_fit import pairs_touching_at

        excluded = pairs_touching_at(arm, home, _non_adjacent_pairs(spec_links))
    return RobotSpec(
        name=name, joint_lower_rad=lower, joint_upper_rad=upper, joint_speed_limit_rad_s=speed, home_q_rad=home,
        ee_link_index=ee_index, joint_torque_limit_n_m=torque, urdf=urdf, urdf_file=arm.path, ee_link=arm.ee_link,
        joint_indices=tuple(arm.chain), link_joint_count=spec_links, link_names=arm.link_names, root_link=arm.root,
        joint_names=tuple(j.name for j in chain), motor_force_n_m=motor, frozen_joints=frozen,
        shoulder_world_m=shoulder, reach_m=float(reach), workspace_yaw_rad=yaw_rad, workspace_anchor_m=anchor,
        ee_link_reach_mesh_m=mesh_reach, ee_link_reach_capsule_m=capsule_reach, tangent=str(data.get("tangent", "up")),
        self_clearance_m=self_clearance, self_pairs_excluded=excluded,
        self_row_pairs_given=_self_pairs(arm, data, spec_links),
        speed_source=str(limits.get("speed_source", "the URDF's velocity limits" if speed_limit_rad_s is None
                                    else "--speed-limit")))


def _non_adjacent_pairs(link_joint_count: tuple[int, ...]) -> tuple[tuple[int, int], ...]:
    """Every link pair (a < b, -1 the root) with at least one rigid body between them."""
    counts = {-1: 0, **dict(enumerate(link_joint_count))}
    links = sorted(counts)
    return tuple((a, b) for i, a in enumerate(links) for b in links[i + 1:]
                 if abs(counts[a] - counts[b]) >= SELF_PAIR_MIN_BODIES)


def _self_pairs(arm: UrdfArm, data: dict[str, Any],
                link_joint_count: tuple[int, ...]) -> tuple[tuple[int, int], ...] | None:
    """The data file's `self_pairs` ([[link name, link name], ...]) as PyBullet index pairs (a < b),
    each checked to be a non-adjacent pair of the arm; None when the file has none."""
    if "self_pairs" not in data:
        return None
    counts = {-1: 0, **dict(enumerate(link_joint_count))}
    out = []
    for pair in data["self_pairs"]:
        if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(n, str) for n in pair):
            raise InputError("self_pairs", f"{pair!r} is not two link names")
        known = {arm.root, *arm.link_names}
        for link in pair:
            if link not in known:
                raise InputError("self_pairs", f"{link!r} is not a link of {arm.path}")
        a, b = sorted(arm.link_index(n) for n in pair)
        if abs(counts[a] - counts[b]) < SELF_PAIR_MIN_BODIES:
            raise InputError("self_pairs", f"{pair!r} are neighbours (one joint apart): they touch by design")
        out.append((a, b))
    return tuple(sorted(set(out)))


def _frozen(arm: UrdfArm, k: int) -> float:
    from .urdf import frozen_value

    return frozen_value(arm.joints[k])


REACH_SAMPLES = 2000
"""Random configurations the reach of a plain URDF arm is estimated over."""
REACH_SEED = 0


def _sampled_ee_m(arm: UrdfArm, lower: NDArray[np.float64], upper: NDArray[np.float64]) -> NDArray[np.float64]:
    """The EE point (REACH_SAMPLES, 3) [m] at REACH_SAMPLES configurations drawn inside the limits
    (fixed seed)."""
    from .urdf import link_frames

    rng = np.random.default_rng(REACH_SEED)
    ee = arm.link_index(arm.ee_link)
    return np.array([link_frames(arm, rng.uniform(lower, upper))[ee][1] for _ in range(REACH_SAMPLES)])


HOME_AZIMUTH_MIN_FRACTION = 0.1
"""A home EE point nearer the shoulder's vertical than this fraction of the reach (an arm standing
straight up) names no facing direction: the suites keep the iiwa's side."""


@functools.lru_cache(maxsize=1)
def _reference_placement() -> tuple[float, float]:
    """The iiwa's (the suites' own arm): its home EE point's azimuth about its shoulder [rad], and
    its sampled EE centroid's height above the shoulder over its reach."""
    ref = named_robot("iiwa")
    arm = read_urdf(ref.pybullet_file(), ref.ee_link)
    samples = _sampled_ee_m(arm, ref.joint_lower_rad, ref.joint_upper_rad)
    return _placement(arm, ref.home_q_rad, samples, ref.shoulder_world_m, ref.reach_m)


def _placement(arm: UrdfArm, home: NDArray[np.float64], samples_m: NDArray[np.float64],
               shoulder: NDArray[np.float64], reach_m: float) -> tuple[float, float]:
    """The home EE point's azimuth about the shoulder [rad] (NaN when it stands over the shoulder)
    and the sampled EE points' centroid height above the shoulder over the reach."""
    from .urdf import link_frames

    home_ee = link_frames(arm, home)[arm.link_index(arm.ee_link)][1] - shoulder
    azimuth = math.atan2(float(home_ee[1]), float(home_ee[0])) \
        if math.hypot(float(home_ee[0]), float(home_ee[1])) >= HOME_AZIMUTH_MIN_FRACTION * reach_m else math.nan
    centroid = samples_m.mean(axis=0) - shoulder
    return azimuth, float(centroid[2]) / reach_m if reach_m > 0.0 else 0.0


def _suite_placement(arm: UrdfArm, home: NDArray[np.float64], samples_m: NDArray[np.float64],
                     shoulder: NDArray[np.float64], reach_m: float) -> tuple[float, NDArray[np.float64]]:
    """A plain URDF arm's suite yaw [rad] and anchor [m] (`RobotSpec.workspace_anchor_m`): the suites
    turned to the side its home posture faces, as the iiwa's face its home (the named arms' data
    files do the same by hand: the Panda's and xArm6's 180 deg), and moved up or down so that the
    arm's sampled EE centroid sits where the iiwa's does relative to the reach (a PUMA whose
    joint limits keep the EE below the shoulder gets its suites lower)."""
    ref_azimuth, ref_height = _reference_placement()
    azimuth, height = _placement(arm, home, samples_m, shoulder, reach_m)
    yaw = 0.0 if math.isnan(azimuth) or math.isnan(ref_azimuth) else azimuth - ref_azimuth
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    return yaw, shoulder + np.array([0.0, 0.0, (height - ref_height) * reach_m])


@functools.lru_cache(maxsize=8)
def named_robot(name: str) -> RobotSpec:
    """The named arm's spec from its data file; InputError naming the arms otherwise."""
    if name not in NAMED_ARMS:
        raise InputError("robot", f"unknown arm {name!r}; use one of {list(NAMED_ARMS)} or --urdf PATH --ee-link NAME")
    path = os.path.join(DATA_DIR, f"{name}.toml")
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    urdf_rel = str(data["urdf"])
    arm = read_urdf(os.path.join(pybullet_data_dir(), urdf_rel), str(data["ee_link"]))
    return _from_urdf(arm, name, urdf_rel, data, None, f"robot_data/{name}.toml")


@functools.lru_cache(maxsize=8)
def urdf_robot(path: str, ee_link: str, speed_limit_rad_s: float | None = None) -> RobotSpec:
    """Any serial arm: limits from the URDF (`speed_limit_rad_s` [rad/s] on every joint when the
    URDF gives none), the EE point at `ee_link`'s frame origin, named by the file (`NAME-urdf` when
    that is a named robot's name: its limits and EE link are not the data file's); InputError for
    a missing or bad file, an unknown link, no movable joint, or no velocity limits without
    `speed_limit_rad_s`."""
    arm = read_urdf(path, ee_link)
    name = os.path.splitext(os.path.basename(path))[0]
    if name in (*NAMED_ARMS, "husky", "auto"):           # pybullet_data's panda.urdf is not the named Panda
        name = f"{name}-urdf"
    return _from_urdf(arm, name, _recorded_urdf(path), {}, speed_limit_rad_s, "urdf")


def robot_spec(robot: str, urdf: str = "", ee_link: str = "", speed_limit_rad_s: float = 0.0) -> RobotSpec:
    """The arm a configuration names: `urdf` (with `ee_link`) when given, else the named `robot`
    ("auto" is the iiwa). `speed_limit_rad_s` 0: none given."""
    limit = speed_limit_rad_s if speed_limit_rad_s > 0.0 else None
    if urdf:
        if not ee_link:
            raise InputError("ee_link", "--urdf needs --ee-link NAME (the link whose frame origin is the EE point)")
        return urdf_robot(urdf, ee_link, limit)
    if ee_link:
        raise InputError("ee_link", "--ee-link goes with --urdf PATH")
    return named_robot("iiwa" if robot == "auto" else robot)
