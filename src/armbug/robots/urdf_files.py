"""URDF files PyBullet and Pinocchio load for an arm (`RobotSpec`): the arm's own file, or, when
it has movable joints off the chain to the EE link (a gripper's fingers), a copy in which those
are fixed at their held value, so that the loaded model has exactly the controlled joints; and
the capsule model's copy (links' geometry replaced by their capsules). Written once per process
into a temporary folder removed at exit; mesh paths made absolute.
"""

from __future__ import annotations

import atexit
import copy
import functools
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from ..core.proximity import Capsules
from ..core.robot_spec import RobotSpec
from ..core.urdf import CONTINUOUS_LIMIT_RAD, axis_rotation, resolve_mesh_path, rotation_rpy, rpy_from_rotation

_folder: list[str] = []
_cache: dict[tuple[str, ...], str] = {}


def _temp_folder() -> str:
    if not _folder or not os.path.isdir(_folder[0]):
        folder = tempfile.mkdtemp(prefix="armbug-urdf-")
        atexit.register(shutil.rmtree, folder, True)
        _folder[:] = [folder]
    return _folder[0]


def _spec_key(spec: RobotSpec, kind: str) -> tuple[str, ...]:
    return (kind, spec.name, spec.pybullet_file(), spec.ee_link)


def _freeze(tree: Any, spec: RobotSpec) -> None:
    """Make the spec's frozen joints fixed, their held value folded into the origin."""
    frozen = {spec_joint: value for spec_joint, value in spec.frozen_joints}
    joints = tree.getroot().findall("joint")
    ordered = _pybullet_order(tree)
    for index, value in frozen.items():
        joint = joints[ordered[index]]
        kind = joint.get("type")
        joint.set("type", "fixed")
        if value == 0.0:
            continue
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        axis_element = joint.find("axis")
        axis = np.array([float(v) for v in (axis_element.get("xyz", "1 0 0") if axis_element is not None
                                             else "1 0 0").split()])
        rotation = rotation_rpy(tuple(rpy))
        if kind == "prismatic":
            xyz = xyz + rotation @ (axis * value)
        else:
            rpy = list(rpy_from_rotation(rotation @ axis_rotation(axis, value)))
        origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
        origin.set("rpy", " ".join(repr(float(v)) for v in rpy))


def _pybullet_order(tree: Any) -> list[int]:
    """File positions of the joints in PyBullet's (depth-first) order."""
    joints = tree.getroot().findall("joint")
    parent = [(j.find("parent").get("link") if j.find("parent") is not None else "") for j in joints]
    child = [(j.find("child").get("link") if j.find("child") is not None else "") for j in joints]
    roots = [link.get("name") for link in tree.getroot().findall("link") if link.get("name") not in child]
    order: list[int] = []

    def visit(name: str | None) -> None:
        for k, p in enumerate(parent):
            if p == name:
                order.append(k)
                visit(child[k])

    visit(roots[0] if roots else None)
    return order


def _absolute_meshes(tree: Any, urdf_dir: str) -> None:
    for mesh in tree.getroot().iter("mesh"):
        name = mesh.get("filename")
        if name:
            mesh.set("filename", resolve_mesh_path(name, urdf_dir))


@functools.lru_cache(maxsize=32)
def _has_package_meshes(path: str) -> bool:
    """True when the URDF names a mesh by a URI (`package://`, `file://`) that PyBullet and
    Pinocchio would not find from the file's own folder."""
    return any((mesh.get("filename") or "").startswith(("package://", "file://"))
               for mesh in ET.parse(path).getroot().iter("mesh"))


@functools.lru_cache(maxsize=32)
def _visual_only(path: str) -> bool:
    """True when the URDF has <visual> but no <collision> geometry (core.urdf then reads the visuals)."""
    root = ET.parse(path).getroot()
    return root.find("link/collision") is None and root.find("link/visual") is not None


def _visuals_as_collisions(tree: Any) -> None:
    """Give every link a <collision> copy of each of its <visual> elements (origin and geometry)."""
    for link in tree.getroot().findall("link"):
        for visual in link.findall("visual"):
            collision = ET.SubElement(link, "collision")
            for tag in ("origin", "geometry"):
                part = visual.find(tag)
                if part is not None:
                    collision.append(copy.deepcopy(part))


@functools.lru_cache(maxsize=32)
def _has_continuous(path: str) -> bool:
    """True when the URDF has a continuous joint."""
    return any(joint.get("type") == "continuous" for joint in ET.parse(path).getroot().iter("joint"))


def _continuous_as_revolute(tree: Any) -> None:
    """Every continuous joint made revolute within +-CONTINUOUS_LIMIT_RAD (the range core.urdf gives
    it): Pinocchio models a continuous joint by (cos, sin), two configuration numbers for one
    joint, and the stack passes one angle per joint."""
    for joint in tree.getroot().iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit")
        limit.set("lower", repr(-CONTINUOUS_LIMIT_RAD))
        limit.set("upper", repr(CONTINUOUS_LIMIT_RAD))
        for name in ("effort", "velocity"):                 # Pinocchio's parser wants both
            if limit.get(name) is None:
                limit.set(name, "0")


def _write(tree: Any, name: str) -> str:
    path = os.path.join(_temp_folder(), name)
    tree.write(path, encoding="unicode")
    return path


def loadable_urdf(spec: RobotSpec) -> str:
    """The file to load for `spec`: its URDF, or a copy with the frozen joints fixed, the mesh
    paths absolute, continuous joints revolute within one turn each way and, in a URDF with
    visuals only, the visuals copied as collisions (when it has frozen joints, names meshes by
    `package://`, has a continuous joint or has no <collision>)."""
    source = spec.pybullet_file()
    if not spec.frozen_joints and not _has_package_meshes(source) and not _visual_only(source) \
            and not _has_continuous(source):
        return source
    key = _spec_key(spec, "loadable")
    if key not in _cache or not os.path.exists(_cache[key]):
        tree = ET.parse(source)
        _absolute_meshes(tree, os.path.dirname(os.path.abspath(source)))
        _freeze(tree, spec)
        if _visual_only(source):
            _visuals_as_collisions(tree)
        _continuous_as_revolute(tree)
        _cache[key] = _write(tree, f"{spec.name}_{len(_cache)}.urdf")
    return _cache[key]




def _capsule_collision(a: np.ndarray, b: np.ndarray, radius: float) -> ET.Element:
    """A URDF <collision> with a capsule from a to b (its z axis) in the link frame."""
    mid, d = 0.5 * (a + b), b - a
    length = float(math.sqrt(float(d @ d)))
    if length > 0.0:
        u = d / length
        pitch, yaw = math.acos(max(-1.0, min(1.0, float(u[2])))), math.atan2(float(u[1]), float(u[0]))
    else:
        pitch = yaw = 0.0
    x, y, z = (float(v) for v in mid)
    return ET.fromstring(f'<collision><origin rpy="0 {pitch!r} {yaw!r}" xyz="{x!r} {y!r} {z!r}"/>'
                         f'<geometry><capsule radius="{float(radius)!r}" length="{length!r}"/></geometry></collision>')


def capsule_urdf(spec: RobotSpec, capsules: Capsules) -> str:
    """A URDF of the arm with every moving link's geometry replaced by its capsules (PyBullet
    link k by capsules[k]) and every other link's removed (written once per arm)."""
    key = _spec_key(spec, "capsules")
    if key in _cache and os.path.exists(_cache[key]):
        return _cache[key]
    source = loadable_urdf(spec)
    tree = ET.parse(source)
    by_name = dict(zip(spec.link_names, capsules))
    for link in tree.getroot().findall("link"):
        for tag in ("collision", "visual"):
            for element in link.findall(tag):
                link.remove(element)
        for capsule in by_name.get(link.get("name", ""), ()):
            link.append(_capsule_collision(*capsule))
    _cache[key] = _write(tree, f"{spec.name}_capsules_{len(_cache)}.urdf")
    return _cache[key]
