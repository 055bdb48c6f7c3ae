"""Replay an `armbug run --out DIR` trial in a fresh PyBullet client and check it independently.

From DIR/result.json's `robot` object (urdf, ee_link, dof) and DIR/trajectory.npz's recorded q,
with none of armbug's simulation code: load the URDF (fixed base at the origin), find the movable
joints on the way to ee_link by walking PyBullet's own parent indices, hold every other movable
joint at 0, and check

- FK(q) against the recorded x (max error [m]);
- q inside the URDF's position limits, and, for a named arm, inside its data file's datasheet
  limits and speed limits (core/robot_data/NAME.toml, read as plain TOML);
- every link's clearance from every obstacle of DIR/scenario.json (bodies built here; a point is
  a 2 mm ball, as armbug models it) against result.json's min_clearance_arm;
- the smallest distance between links with two or more joints between them (self-clearance):
  no pair touches, and under the QP (whose self rows are on by default) every pair keeps the
  arm's self_clearance_m (1 cm) less 2 mm; for a plain URDF (no data file), the pairs whose
  meshes touch at its zero pose touch by design and are left out (`touching_at_home`);
- the final orientation error against target_orientation, where the scenario has one (checked
  on a reached trial).

    python benchmarks/replay_check.py DIR [--stride K] [--json]

Prints one JSON object; exit 1 when a check fails (FK > 1 mm, a limit crossed, a link inside the
clearance the result claims by more than 1 mm, a touching link pair, orientation error > 1 deg).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
import pybullet_data
import tomllib

FK_TOLERANCE_M = 1e-3
LIMIT_TOLERANCE_RAD = 1e-6
SPEED_TOLERANCE = 1.02
"""Joint speed may exceed the datasheet limit by 2 % (the dynamic motors' overshoot)."""
CLEARANCE_TOLERANCE_M = 1e-3
SELF_CLEARANCE_M = 0.01
"""Non-adjacent links keep this apart [m] under the QP (a data file's self_clearance_m overrides it)."""
SELF_TOLERANCE_M = 2e-3
"""... less this [m] (the QP's slack and the damper's one-step overshoot)."""
ORIENTATION_TOLERANCE_DEG = 1.0
POINT_RADIUS_M = 0.002
DATA_DIR = Path(__file__).resolve().parents[1] / "src" / "armbug" / "core" / "robot_data"


def _package_free(urdf: str, folder: str) -> str:
    """`urdf`, or a copy in `folder` whose `package://PKG/rest` mesh names are absolute: PKG/rest, then
    rest, looked up from the URDF's folder and its parents (PyBullet does not read package:// URIs)."""
    text = Path(urdf).read_text()
    if "package://" not in text:
        return urdf
    here = Path(urdf).resolve().parent

    def found(match: re.Match[str]) -> str:
        rest = match.group(1)
        for name in (rest, rest.split("/", 1)[-1]):
            for base in (here, *here.parents):
                if (base / name).is_file():
                    return str(base / name)
        return match.group(0)

    out = Path(folder) / Path(urdf).name
    out.write_text(re.sub(r"package://([^\"']+)", found, text))
    return str(out)


def _body(cid: int, obstacle: dict[str, Any]) -> int:
    kind, center = obstacle["type"], obstacle["center"]
    if kind == "box":
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=obstacle["half_extents"], physicsClientId=cid)
        orientation = obstacle.get("orientation", [0.0, 0.0, 0.0, 1.0])
    else:
        radius = obstacle.get("radius", POINT_RADIUS_M)
        shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=radius, physicsClientId=cid)
        orientation = [0.0, 0.0, 0.0, 1.0]
    return int(pb.createMultiBody(0.0, shape, -1, center, orientation, physicsClientId=cid))


def _chain(cid: int, body: int, ee_link: str) -> tuple[list[int], int, list[int]]:
    """(the movable joints root -> ee_link, ee_link's index, each link's count of chain joints above it)."""
    infos = [pb.getJointInfo(body, j, physicsClientId=cid) for j in range(pb.getNumJoints(body, physicsClientId=cid))]
    names = [i[12].decode() for i in infos]
    ee = names.index(ee_link)
    path, link = [], ee
    while link >= 0:
        path.append(link)
        link = infos[link][16]
    chain = [j for j in reversed(path) if infos[j][2] != pb.JOINT_FIXED]
    counts = []
    for k in range(len(infos)):
        above, link = 0, k
        while link >= 0:
            above += link in chain
            link = infos[link][16]
        counts.append(above)
    return chain, ee, counts


def replay(run: Path, stride: int) -> dict[str, Any]:
    result = json.loads((run / "result.json").read_text())
    scenario = json.loads((run / "scenario.json").read_text())
    data = np.load(run / "trajectory.npz")
    robot = result["robot"]
    q, qd, x = data["q"], data["qd"], data["x"]
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        urdf = robot["urdf"]
        urdf = urdf if os.path.isabs(urdf) else os.path.join(pybullet_data.getDataPath(), urdf)
        with tempfile.TemporaryDirectory() as folder:
            body = pb.loadURDF(_package_free(urdf, folder), useFixedBase=True, physicsClientId=cid)
        chain, ee, counts = _chain(cid, body, robot["ee_link"])
        checks: dict[str, Any] = {"dof": len(chain) == robot["dof"] == q.shape[1]}
        infos = [pb.getJointInfo(body, j, physicsClientId=cid) for j in chain]
        lower, upper = np.array([i[8] for i in infos]), np.array([i[9] for i in infos])
        checks["urdf_limits"] = bool(np.all(q >= lower - LIMIT_TOLERANCE_RAD)
                                     and np.all(q <= upper + LIMIT_TOLERANCE_RAD))
        sheet = DATA_DIR / f"{robot['name']}.toml"
        if sheet.exists():
            limits = tomllib.loads(sheet.read_text())["limits"]
            speed = np.array(limits["speed_rad_s"]) if "speed_rad_s" in limits else np.deg2rad(limits["speed_deg_s"])
            checks["datasheet_speed"] = bool(np.all(np.abs(qd) <= SPEED_TOLERANCE * speed))
            if "lower_rad" in limits:
                checks["datasheet_limits"] = bool(np.all(q >= np.array(limits["lower_rad"]) - LIMIT_TOLERANCE_RAD)
                                                  and np.all(q <= np.array(limits["upper_rad"]) + LIMIT_TOLERANCE_RAD))
        obstacles = [_body(cid, o) for o in scenario["obstacles"]]
        pairs = [(a, b) for a in range(-1, len(counts)) for b in range(a + 1, len(counts))
                 if abs((counts[a] if a >= 0 else 0) - counts[b]) >= 2]
        if not sheet.exists():                      # a plain URDF: pairs that touch at its zero pose touch by design
            for j, lo, hi in zip(chain, lower, upper):
                pb.resetJointState(body, j, float(min(max(0.0, lo), hi)), physicsClientId=cid)
            by_design = [(a, b) for a, b in pairs
                         if any(c[8] <= 0.0 for c in pb.getClosestPoints(body, body, 0.0, a, b, physicsClientId=cid))]
            pairs = [pair for pair in pairs if pair not in by_design]
            checks["touching_at_home"] = by_design
        fk_error, link_min, self_min = 0.0, math.inf, math.inf
        for k in range(q.shape[0]):
            for j, v in zip(chain, q[k]):
                pb.resetJointState(body, j, float(v), physicsClientId=cid)
            state = pb.getLinkState(body, ee, computeForwardKinematics=True, physicsClientId=cid)
            fk_error = max(fk_error, float(np.linalg.norm(np.array(state[4]) - x[k])))
            if k % stride and k != q.shape[0] - 1:
                continue
            for o, ob in zip(scenario["obstacles"], obstacles):
                offset = POINT_RADIUS_M if o["type"] == "point" else 0.0
                found = pb.getClosestPoints(body, ob, 5.0, physicsClientId=cid)
                moving = [c[8] + offset for c in found if c[3] >= 0 and counts[c[3]] > 0]
                if moving:
                    link_min = min(link_min, min(moving))
            if k % (4 * stride) == 0 or k == q.shape[0] - 1:
                for a, b in pairs:
                    near = pb.getClosestPoints(body, body, 0.05, a, b, physicsClientId=cid)
                    if near:
                        self_min = min(self_min, min(c[8] for c in near))
        checks["fk_error_m"] = fk_error
        checks["fk"] = fk_error <= FK_TOLERANCE_M
        checks["min_link_clearance_m"] = link_min
        claimed = result.get("min_clearance_arm")
        checks["link_clearance_as_claimed"] = claimed is None or link_min >= claimed - CLEARANCE_TOLERANCE_M
        checks["min_self_clearance_m"] = self_min if math.isfinite(self_min) else None
        checks["no_self_touch"] = not (self_min <= 0.0)
        if result.get("controller") == "qp" and math.isfinite(self_min):
            own = tomllib.loads(sheet.read_text()).get("self_clearance_m", SELF_CLEARANCE_M) if sheet.exists() \
                else SELF_CLEARANCE_M
            checks["self_clearance_kept"] = self_min >= own - SELF_TOLERANCE_M
        else:
            checks["self_clearance_kept"] = True
        target = scenario.get("target_orientation")
        if target is not None:
            quat = np.array(state[5])
            dot = min(1.0, abs(float(np.dot(quat, target))) / float(np.linalg.norm(target)))
            checks["final_orientation_error_deg"] = math.degrees(2.0 * math.acos(dot))
            if result["status"] == "reached":
                checks["orientation"] = checks["final_orientation_error_deg"] <= ORIENTATION_TOLERANCE_DEG
        checks["ok"] = all(v for k, v in checks.items() if isinstance(v, bool))
        return {"run": str(run), "robot": robot, "status": result["status"], **checks}
    finally:
        pb.disconnect(physicsClientId=cid)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="an `armbug run --out` directory")
    parser.add_argument("--stride", type=int, default=2, help="check link clearances every K steps (default 2)")
    args = parser.parse_args()
    report = replay(args.run, max(1, args.stride))
    print(json.dumps(report))
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
