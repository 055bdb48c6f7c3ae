"""A serial arm read from a URDF file, in pure Python (xml.etree): its links, joints and the chain
from the root to a named end-effector link, in PyBullet's link order.

PyBullet numbers a URDF's links depth-first from the root, each link's children in the order of
their joints in the file, and gives every link the index of the joint that carries it (the root
is -1). `UrdfArm` keeps that order, so its indices are PyBullet's (tests/test_robots.py checks
them against `getJointInfo` for every named arm). The controlled joints are the movable joints
on the path from the root to the end-effector link; every other movable joint (a gripper's
fingers) is held at its `frozen_value`. A URDF with no <collision> element at all (the PUMA 560's
and AL5D's of Robotics Toolbox) is checked on its <visual> geometry instead (robots.urdf_files
loads it so). Bad files raise InputError naming the field.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .errors import InputError

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
"""Joint types an arm's controller drives (one degree of freedom each)."""
SUPPORTED_TYPES = (*MOVABLE_TYPES, "fixed")
MAX_URDF_BYTES = 20_000_000
"""A URDF larger than this [bytes] is refused (the named arms' are ~20 kB)."""
MIN_AXIS_NORM = 1e-9
"""A joint axis shorter than this names no direction."""
MESH_FORMATS = (".stl", ".obj")
"""Collision mesh files armbug reads (core.capsule_fit) and PyBullet collides."""
CONTINUOUS_LIMIT_RAD = math.pi
"""A continuous joint's position range is taken as +-this [rad] (one turn)."""


@dataclass(frozen=True)
class UrdfCollision:
    """One <collision> element: its pose in the link frame and its geometry."""

    xyz_m: tuple[float, ...]
    rpy_rad: tuple[float, ...]
    kind: str
    """"mesh", "box", "cylinder", "sphere" or "capsule"."""
    mesh_file: str | None = None
    """The mesh's absolute path (None for a primitive)."""
    scale: tuple[float, ...] = (1.0, 1.0, 1.0)
    size_m: tuple[float, ...] = ()
    """box: (x, y, z) edge lengths; cylinder / capsule: (radius, length); sphere: (radius,)."""


@dataclass(frozen=True)
class UrdfJoint:
    """One <joint>: its type, parent and child link names, origin and axis; limits [rad or m,
    rad/s or m/s, N m or N] (NaN where the file gives none)."""

    name: str
    type: str
    parent: str
    child: str
    xyz_m: tuple[float, ...]
    rpy_rad: tuple[float, ...]
    axis: tuple[float, ...]
    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class UrdfArm:
    """A URDF's tree in PyBullet's order and the chain to `ee_link` (see the module docstring)."""

    path: str
    root: str
    joints: tuple[UrdfJoint, ...]
    """Every joint in PyBullet's order: joint k carries PyBullet link k."""
    collisions: dict[str, tuple[UrdfCollision, ...]] = field(default_factory=dict)
    ee_link: str = ""
    chain: tuple[int, ...] = ()
    """Indices (into `joints`) of the controlled joints, root to EE."""
    link_joint_count: tuple[int, ...] = ()
    """Per PyBullet link (0..): how many of the chain's joints, from the first, move it."""

    @property
    def link_names(self) -> tuple[str, ...]:
        """PyBullet link k's name (the child of joint k)."""
        return tuple(j.child for j in self.joints)

    @property
    def frozen(self) -> tuple[int, ...]:
        """Movable joints off the chain (held still), as indices into `joints`."""
        return tuple(k for k, j in enumerate(self.joints) if j.type in MOVABLE_TYPES and k not in self.chain)

    def link_index(self, name: str) -> int:
        """PyBullet's index of link `name` (-1 for the root)."""
        return -1 if name == self.root else self.link_names.index(name)


def _floats(text: str | None, count: int, where: str, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * count
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise InputError("urdf", f"{where}: {text!r} is not {count} numbers") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise InputError("urdf", f"{where}: {text!r} is not {count} finite numbers")
    return values


def _attr_float(element: ET.Element | None, name: str) -> float:
    if element is None or element.get(name) is None:
        return math.nan
    try:
        return float(element.get(name, ""))
    except ValueError:
        raise InputError("urdf", f"limit {name}={element.get(name)!r} is not a number") from None


def resolve_mesh_path(filename: str, urdf_dir: str) -> str:
    """An absolute mesh path: `package://PKG/rest` and relative names are looked up from the
    URDF's folder and its parents (as PyBullet does), then, for a `package://` name, `rest`
    without the package's name from the same folders (a URDF shipped inside its own package,
    whose folder is named otherwise, e.g. `abb_irb140_support` meshes in
    `abb_irb140_description/`); the name as given from the URDF's folder when nothing exists."""
    rest = filename[len("package://"):] if filename.startswith("package://") else filename
    if filename.startswith("file://"):
        rest = filename[len("file://"):]
    if os.path.isabs(rest):
        return rest
    tries = [rest]
    if filename.startswith("package://") and "/" in rest:
        tries.append(rest.split("/", 1)[1])
    for name in tries:
        folder = urdf_dir
        while True:
            candidate = os.path.join(folder, name)
            if os.path.isfile(candidate):
                return os.path.abspath(candidate)
            parent = os.path.dirname(folder)
            if parent == folder:
                break
            folder = parent
    return os.path.abspath(os.path.join(urdf_dir, rest))


def _collision(element: ET.Element, urdf_dir: str, where: str) -> UrdfCollision | None:
    origin = element.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, where)
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, where)
    geometry = element.find("geometry")
    if geometry is None or len(geometry) == 0:
        return None
    shape = geometry[0]
    if shape.tag == "mesh":
        scale = _floats(shape.get("scale"), 3, where, 1.0)
        mesh_file = resolve_mesh_path(shape.get("filename", ""), urdf_dir)
        if not os.path.isfile(mesh_file):
            raise InputError("urdf", f"{where}: collision mesh {shape.get('filename', '')!r} not found "
                                     f"(looked in the URDF's folder and its parents)")
        if not mesh_file.lower().endswith(MESH_FORMATS):
            raise InputError("urdf", f"{where}: collision mesh {shape.get('filename', '')!r} is not an STL or OBJ "
                                     "file (convert it, or give a primitive)")
        return UrdfCollision(xyz, rpy, "mesh", mesh_file, scale=scale)
    if shape.tag == "box":
        return UrdfCollision(xyz, rpy, "box", size_m=_floats(shape.get("size"), 3, where))
    if shape.tag in ("cylinder", "capsule"):
        size = (_attr_float(shape, "radius"), _attr_float(shape, "length"))
        return UrdfCollision(xyz, rpy, shape.tag, size_m=size)
    if shape.tag == "sphere":
        return UrdfCollision(xyz, rpy, "sphere", size_m=(_attr_float(shape, "radius"),))
    return None


def read_urdf(path: str, ee_link: str, field_name: str = "urdf") -> UrdfArm:
    """The arm in the URDF file at `path` with its chain to `ee_link` (a link name); InputError
    naming `field_name` (or "ee_link") when the file is missing, does not parse, has no
    movable joint on the way to the link, or when the link is not in it."""
    try:
        size = os.path.getsize(path)
    except OSError:
        raise InputError(field_name, f"{path}: no such file") from None
    if size > MAX_URDF_BYTES:
        raise InputError(field_name, f"{path}: larger than {MAX_URDF_BYTES} bytes")
    try:
        tree = ET.parse(path)
    except (ET.ParseError, OSError, UnicodeDecodeError) as exc:
        raise InputError(field_name, f"{path}: not a URDF file ({exc})") from None
    robot = tree.getroot()
    if robot.tag != "robot":
        raise InputError(field_name, f"{path}: the root element is <{robot.tag}>, not <robot>")
    urdf_dir = os.path.dirname(os.path.abspath(path))
    links = [link.get("name", "") for link in robot.findall("link")]
    if not links:
        raise InputError(field_name, f"{path}: no <link>")
    collisions = {}
    tag = "collision" if robot.find("link/collision") is not None else "visual"    # none: the visuals stand in
    for element in robot.findall("link"):
        name = element.get("name", "")
        found = [_collision(c, urdf_dir, f"link {name}") for c in element.findall(tag)]
        collisions[name] = tuple(c for c in found if c is not None)
    raw = [_joint(j) for j in robot.findall("joint")]
    _check_tree(path, links, raw, field_name)
    children = {j.child for j in raw}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise InputError(field_name, f"{path}: {len(roots)} root links ({roots[:3]}); a serial arm has one")
    ordered: list[UrdfJoint] = []
    stack = [joint for joint in reversed(raw) if joint.parent == roots[0]]   # depth first, as PyBullet
    while stack:                                        # a joint, then its child's subtree, then its sibling
        joint = stack.pop()
        ordered.append(joint)
        stack.extend(below for below in reversed(raw) if below.parent == joint.child)
    if len(ordered) != len(raw):
        stray = next(j.name for j in raw if j not in ordered)
        raise InputError(field_name, f"{path}: joint {stray!r} is not connected to the root {roots[0]!r} (a loop?)")
    if ee_link not in links:
        raise InputError("ee_link", f"{ee_link!r} is not a link of {path} (links: {', '.join(links[:12])}"
                                    f"{', ...' if len(links) > 12 else ''})")
    parent_joint = {j.child: k for k, j in enumerate(ordered)}
    path_joints: list[int] = []
    link = ee_link
    while link in parent_joint:
        k = parent_joint[link]
        path_joints.append(k)
        link = ordered[k].parent
    chain = tuple(k for k in reversed(path_joints) if ordered[k].type in MOVABLE_TYPES)
    if not chain:
        raise InputError(field_name, f"{path}: no movable joint between the root {roots[0]!r} and {ee_link!r}")
    for joint in (ordered[k] for k in chain):
        if joint.lower == joint.upper:
            raise InputError(field_name, f"{path}: joint {joint.name!r} has no range (lower = upper = "
                                         f"{joint.lower:g}); make it fixed")
        if math.hypot(*joint.axis) < MIN_AXIS_NORM:
            raise InputError(field_name, f"{path}: joint {joint.name!r} has a zero axis")
    count: list[int] = []
    for joint in ordered:
        moved = 0
        link = joint.child
        while link in parent_joint:
            j = parent_joint[link]
            if j in chain:
                moved = max(moved, chain.index(j) + 1)
            link = ordered[j].parent
        count.append(moved)
    return UrdfArm(path=os.path.abspath(path), root=roots[0], joints=tuple(ordered), collisions=collisions,
                   ee_link=ee_link, chain=chain, link_joint_count=tuple(count))


def _check_tree(path: str, links: list[str], joints: list[UrdfJoint], field_name: str) -> None:
    """InputError unless the links are named once each and the joints join them as a tree: every
    joint's parent and child a link, no link the child of two joints, none its own parent."""
    seen: set[str] = set()
    for name in links:
        if name in seen:
            raise InputError(field_name, f"{path}: two links are named {name!r}")
        seen.add(name)
    parents: dict[str, str] = {}
    for joint in joints:
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in seen:
                raise InputError(field_name, f"{path}: joint {joint.name!r}'s {role} {link!r} is not a link")
        if joint.parent == joint.child:
            raise InputError(field_name, f"{path}: joint {joint.name!r} joins link {joint.child!r} to itself")
        if joint.child in parents:
            raise InputError(field_name, f"{path}: link {joint.child!r} is the child of two joints "
                                         f"({parents[joint.child]!r}, {joint.name!r}); a serial arm is a tree")
        parents[joint.child] = joint.name


def _joint(element: ET.Element) -> UrdfJoint:
    name = element.get("name", "")
    kind = element.get("type", "")
    if kind not in SUPPORTED_TYPES:
        raise InputError("urdf", f"joint {name!r} has type {kind!r}; a serial arm takes {list(SUPPORTED_TYPES)}")
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None:
        raise InputError("urdf", f"joint {name!r} needs a <parent> and a <child>")
    origin = element.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, f"joint {name}")
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, f"joint {name}")
    axis_element = element.find("axis")
    axis = _floats(axis_element.get("xyz") if axis_element is not None else None, 3, f"joint {name}", 0.0)
    if axis_element is None:
        axis = (1.0, 0.0, 0.0)
    limit = element.find("limit")
    lower, upper = _attr_float(limit, "lower"), _attr_float(limit, "upper")
    if kind == "continuous":
        lower, upper = -CONTINUOUS_LIMIT_RAD, CONTINUOUS_LIMIT_RAD
    if kind in ("revolute", "prismatic") and not (lower <= upper):
        raise InputError("urdf", f"joint {name!r} needs <limit lower=... upper=...> with lower <= upper")
    return UrdfJoint(name=name, type=kind, parent=parent.get("link", ""), child=child.get("link", ""),
                     xyz_m=xyz, rpy_rad=rpy, axis=axis, lower=lower, upper=upper,
                     velocity=_attr_float(limit, "velocity"), effort=_attr_float(limit, "effort"))


def rotation_rpy(rpy: NDArray[np.float64] | tuple[float, ...]) -> NDArray[np.float64]:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (the URDF convention), (3, 3)."""
    cr, sr, cp, sp = math.cos(rpy[0]), math.sin(rpy[0]), math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def axis_rotation(axis: NDArray[np.float64], angle_rad: float) -> NDArray[np.float64]:
    """Rodrigues' rotation by `angle_rad` about the unit `axis` (3,), (3, 3)."""
    a = axis / max(float(np.linalg.norm(axis)), 1e-12)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    out: NDArray[np.float64] = np.eye(3) + math.sin(angle_rad) * k + (1.0 - math.cos(angle_rad)) * (k @ k)
    return out


def rpy_from_rotation(rotation: NDArray[np.float64]) -> tuple[float, float, float]:
    """The URDF roll, pitch, yaw [rad] of a rotation matrix (3, 3)."""
    pitch = math.asin(max(-1.0, min(1.0, -float(rotation[2, 0]))))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(float(rotation[2, 1]), float(rotation[2, 2]))
        yaw = math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))
    else:
        roll, yaw = math.atan2(-float(rotation[1, 2]), float(rotation[1, 1])), 0.0
    return roll, pitch, yaw


def frozen_value(joint: UrdfJoint) -> float:
    """Where a joint off the chain is held [rad or m]: 0 clipped into its limits."""
    lower = joint.lower if math.isfinite(joint.lower) else 0.0
    upper = joint.upper if math.isfinite(joint.upper) else 0.0
    return min(max(0.0, lower), upper)


def link_frames(arm: UrdfArm, q_rad: NDArray[np.float64]) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Forward kinematics in pure numpy: (rotation (3, 3), position (3,) [m]) of every PyBullet
    link's URDF frame at q (the chain's joint values [rad or m]), root at the origin; frozen
    joints at their `frozen_value`."""
    value = {k: float(q_rad[i]) for i, k in enumerate(arm.chain)}
    frames: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    by_child: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {arm.root: (np.eye(3), np.zeros(3))}
    for k, joint in enumerate(arm.joints):
        rotation, position = by_child[joint.parent]
        position = position + rotation @ np.array(joint.xyz_m)
        rotation = rotation @ rotation_rpy(joint.rpy_rad)
        if joint.type in MOVABLE_TYPES:
            v = value.get(k, frozen_value(joint))
            axis = np.array(joint.axis)
            if joint.type == "prismatic":
                position = position + rotation @ (axis * v)
            else:
                rotation = rotation @ axis_rotation(axis, v)
        by_child[joint.child] = (rotation, position)
        frames.append((rotation, position))
    return frames
