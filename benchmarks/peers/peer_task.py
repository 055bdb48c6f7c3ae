"""The task every peer runner solves, kept apart from armbug (a peer imports no armbug code):
scenarios read from armbug's scenario JSON, the robot, the Cartesian servo, the obstacles'
geometry and the metrics, and the runners' command line.

A scenario file is what `armbug scenario --suite S --seed N` prints, or a JSON list of such
objects, or a list of `{"scenario": {...}, "q_start": [...]}` entries (start the arm there:
armbug's own start configuration, for a like-for-like start); without `q_start` the start is
PyBullet's position IK from the robot's home. Units: m, s, rad.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

DT_S = 1.0 / 240.0
"""Control period [s] (armbug's, the write-up's PyBullet step)."""
MAX_TIME_S = 30.0
"""Simulated time before a run is a timeout [s] (armbug's default)."""
REACH_TOLERANCE_M = 0.005
"""Reached: |x - target| < 5 mm (armbug's)."""
SPEED_CAP_M_S = 0.3
"""Cartesian speed cap of the end effector [m/s] (armbug's `max_speed`)."""
SERVO_GAIN_1_S = 5.0
"""Proportional servo gain [1/s]: v_des = clip(K (target - x), SPEED_CAP)."""
STALL_SPEED_M_S, STALL_TIME_S = 1e-3, 2.0
"""A run is stalled when the EE moved slower than 1 mm/s for 2 s away from the goal (armbug's deadlock rule)."""
PATH_VELOCITY_STEP_S = 1e-3
"""A path's velocity is its finite difference over this [s]."""
TRAJECTORY_TOLERANCE_M = 1e-9
"""An exported obstacle trajectory (compare.py: armbug's own positions) and this runner's reading of
the obstacle's motion may differ by at most this [m] at any sample, else the run is refused."""
POINT_RADIUS_M = 0.001
"""A point obstacle becomes a ball this small in a peer's collision model (added back to distances)."""


@dataclass(frozen=True)
class Robot:
    """A fixed-base serial arm from a URDF: the end-effector link (its frame origin is the EE point)
    and the joint speed limits [rad/s] (None: the URDF's own)."""

    urdf: str
    ee_link: str
    qd_max_rad_s: tuple[float, ...] | None
    ee_link_index: int | None = None
    rtb_model: str | None = None
    """Robotics Toolbox's own model of this arm (`rtb.models.<name>`), which NEO runs on instead of
    the URDF (None: rtb reads the URDF)."""


def _pybullet_data(path: str) -> str:
    import pybullet_data

    return os.path.join(pybullet_data.getDataPath(), path)


ROBOTS: dict[str, Callable[[], Robot]] = {
    # pybullet_data's iiwa 14 (armbug's default arm); joint speeds: the iiwa 14 R820 datasheet (the URDF says 10 rad/s)
    "iiwa": lambda: Robot(_pybullet_data("kuka_iiwa/model.urdf"), "lbr_iiwa_link_7",
                          tuple(np.radians([85, 85, 100, 75, 130, 135, 135])), ee_link_index=6),
    # pybullet_data's Franka Panda (armbug's --robot panda: the flange frame panda_hand); joint speeds: Franka's
    # datasheet (= the URDF's). NEO runs on Robotics Toolbox's models.Panda, its own robot (same kinematics:
    # its panda_hand agrees with PyBullet's to 1e-8 m at the ready posture).
    "panda": lambda: Robot(_pybullet_data("franka_panda/panda.urdf"), "panda_hand",
                           (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61), rtb_model="Panda"),
}
"""Named robots (`--robot`); any other arm: `--urdf PATH --ee-link NAME`."""


@dataclass(frozen=True)
class Obstacle:
    """An obstacle as armbug's scenario JSON gives it: kind point | sphere | box, centre [m] at
    t = 0, radius [m] (sphere), half extents [m] and orientation quaternion [x, y, z, w] (box),
    and its motion: a constant velocity [m/s], or the scenario's `path` or `sweep` object
    (docs/manual/files.md, read here with numpy alone)."""

    kind: str
    center: np.ndarray
    radius: float = 0.0
    half_extents: np.ndarray | None = None
    quaternion_xyzw: np.ndarray | None = None
    velocity: np.ndarray | None = None
    path: dict[str, Any] | None = None
    sweep: dict[str, Any] | None = None

    @property
    def moving(self) -> bool:
        """Whether the obstacle moves at all."""
        return self.velocity is not None or self.path is not None or self.sweep is not None

    def center_at(self, t_s: float) -> np.ndarray:
        """The centre [m] at time t [s]."""
        if self.path is not None:
            times, points = np.asarray(self.path["times"], float), np.asarray(self.path["points"], float)
            if self.path.get("end", "hold") == "loop" and t_s >= times[-1]:
                t_s = times[0] + (t_s - times[0]) % (times[-1] - times[0])
            return np.array([np.interp(t_s, times, points[:, k]) for k in range(points.shape[1])])
        if self.sweep is not None:
            axis = np.asarray(self.sweep["axis"], float)
            axis = axis / np.linalg.norm(axis)
            phase = float(self.sweep.get("phase", 0.0))
            w = 2.0 * math.pi / float(self.sweep["period"])
            return self.center + float(self.sweep["amplitude"]) * (math.sin(w * t_s + phase) - math.sin(phase)) * axis
        return self.center if self.velocity is None else self.center + self.velocity * t_s

    def velocity_at(self, t_s: float) -> np.ndarray:
        """The centre's velocity [m/s] at time t [s] (a path: the difference over the next 1 ms)."""
        if self.path is not None:
            return (self.center_at(t_s + PATH_VELOCITY_STEP_S) - self.center_at(t_s)) / PATH_VELOCITY_STEP_S
        if self.sweep is not None:
            axis = np.asarray(self.sweep["axis"], float)
            axis = axis / np.linalg.norm(axis)
            w = 2.0 * math.pi / float(self.sweep["period"])
            return float(self.sweep["amplitude"]) * w * math.cos(w * t_s + float(self.sweep.get("phase", 0.0))) * axis
        return np.zeros(3) if self.velocity is None else self.velocity

    def rotation(self) -> np.ndarray:
        """(3, 3) world-from-box rotation."""
        x, y, z, w = (self.quaternion_xyzw if self.quaternion_xyzw is not None else (0.0, 0.0, 0.0, 1.0))
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])

    def distance_normal(self, p: np.ndarray, t_s: float = 0.0) -> tuple[float, np.ndarray]:
        """Distance [m] from point p to the surface (negative inside a box or ball) and the unit
        normal from the surface towards p."""
        c = self.center_at(t_s)
        if self.kind in ("point", "sphere"):
            d = p - c
            n = float(np.linalg.norm(d))
            return n - self.radius, (d / n if n > 0 else np.array([0.0, 0.0, 1.0]))
        rot = self.rotation()
        local = rot.T @ (p - c)
        h = self.half_extents if self.half_extents is not None else np.zeros(3)
        q = np.abs(local) - h
        if np.all(q <= 0):                                   # inside: the nearest face
            k = int(np.argmax(q))
            normal_local = np.zeros(3)
            normal_local[k] = math.copysign(1.0, local[k])
            return float(q[k]), rot @ normal_local
        closest = np.clip(local, -h, h)
        d = local - closest
        n = float(np.linalg.norm(d))
        return n, rot @ (d / n)


def obstacle_from_json(entry: dict[str, Any]) -> Obstacle:
    """One obstacle of a 3-D armbug scenario; a shape or motion this runner does not model is an error."""
    kind = entry["type"]
    if kind not in ("point", "sphere", "box"):
        raise SystemExit(f"peer: obstacle type {kind!r} is not modelled (point, sphere, box)")
    unknown = set(entry) - {"type", "center", "radius", "half_extents", "orientation", "velocity", "path", "sweep"}
    if unknown:
        raise SystemExit(f"peer: obstacle keys {sorted(unknown)} are not modelled (extend Obstacle.center_at)")
    return Obstacle(kind, np.asarray(entry["center"], float), float(entry.get("radius", 0.0)),
                    np.asarray(entry["half_extents"], float) if "half_extents" in entry else None,
                    np.asarray(entry["orientation"], float) if "orientation" in entry else None,
                    np.asarray(entry["velocity"], float) if "velocity" in entry else None,
                    entry.get("path"), entry.get("sweep"))


@dataclass(frozen=True)
class Task:
    """One run: name, seed, start and target [m], d_min [m], obstacles, optional start q [rad]."""

    name: str
    seed: int | None
    start: np.ndarray
    target: np.ndarray
    d_min: float
    obstacles: tuple[Obstacle, ...]
    q_start: np.ndarray | None


def load_tasks(paths: list[Path]) -> list[Task]:
    """The tasks of scenario files (one scenario, a list of scenarios, or {scenario, q_start} entries)."""
    tasks = []
    for path in paths:
        data = json.loads(path.read_text())
        for entry in data if isinstance(data, list) else [data]:
            scenario = entry.get("scenario", entry)
            if len(scenario["start"]) != 3:
                raise SystemExit(f"peer: {path}: {scenario.get('name')} is not a 3-D scenario")
            q = entry.get("q_start") if "scenario" in entry else None
            obstacles = tuple(obstacle_from_json(o) for o in scenario["obstacles"])
            check_trajectories(scenario.get("name"), obstacles, entry.get("obstacle_trajectories", []))
            tasks.append(Task(scenario["name"], scenario.get("seed"), np.asarray(scenario["start"], float),
                              np.asarray(scenario["target"], float), float(scenario["d_min"]),
                              obstacles, None if q is None else np.asarray(q, float)))
    return tasks


def check_trajectories(name: str | None, obstacles: tuple[Obstacle, ...], trajectories: list[dict[str, Any]]) -> None:
    """Refuse a scenario whose exported obstacle trajectories ({obstacle, dt [s], centers [m]}, armbug's
    positions) this runner's `Obstacle.center_at` does not reproduce within TRAJECTORY_TOLERANCE_M."""
    for traj in trajectories:
        obstacle, dt = obstacles[int(traj["obstacle"])], float(traj["dt"])
        worst = max(float(np.linalg.norm(obstacle.center_at(k * dt) - np.asarray(c, float)))
                    for k, c in enumerate(traj["centers"]))
        if worst > TRAJECTORY_TOLERANCE_M:
            raise SystemExit(f"peer: {name}: obstacle {traj['obstacle']} moves {worst:.3g} m away from the "
                             "exported trajectory")


def servo(x: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Desired EE velocity [m/s]: proportional, capped at SPEED_CAP_M_S."""
    v = SERVO_GAIN_1_S * (target - x)
    n = float(np.linalg.norm(v))
    return v * (SPEED_CAP_M_S / n) if n > SPEED_CAP_M_S else v


def standalone_urdf(robot: Robot) -> str:
    """The robot's URDF as a file another parser can read alone: `package://` mesh paths made
    absolute (relative to the URDF's folder, where pybullet_data keeps them) and every movable
    joint off the root -> EE chain (a gripper's fingers) made fixed; the URDF itself when neither
    applies. Written once per process to a temporary folder."""
    import tempfile
    import xml.etree.ElementTree as ET

    tree = ET.parse(robot.urdf)
    root = tree.getroot()
    folder = os.path.dirname(os.path.abspath(robot.urdf))
    changed = False
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            mesh.set("filename", os.path.join(folder, name[len("package://"):].lstrip("/")))
            changed = True
    parent_joint = {j.find("child").get("link"): j for j in root.iter("joint")}
    chain, link = set(), robot.ee_link
    while link in parent_joint:
        joint = parent_joint[link]
        chain.add(joint.get("name"))
        link = joint.find("parent").get("link")
    for joint in root.iter("joint"):
        if joint.get("type") not in ("fixed", None) and joint.get("name") not in chain:
            joint.set("type", "fixed")
            changed = True
    if not changed:
        return robot.urdf
    out = os.path.join(tempfile.mkdtemp(prefix="peer-urdf-"), os.path.basename(robot.urdf))
    tree.write(out)
    return out


def start_configuration(robot: Robot, task: Task) -> np.ndarray:
    """The task's q_start, else PyBullet's position IK of the start (from q = 0)."""
    if task.q_start is not None:
        return task.q_start
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(robot.urdf, useFixedBase=True, physicsClientId=cid)
        names = [p.getJointInfo(body, j, physicsClientId=cid)[12].decode() for j in
                 range(p.getNumJoints(body, physicsClientId=cid))]
        link = names.index(robot.ee_link)
        q = p.calculateInverseKinematics(body, link, list(task.start), maxNumIterations=500,
                                         residualThreshold=1e-7, physicsClientId=cid)
    finally:
        p.disconnect(cid)
    return np.asarray(q, float)


def shortest_path_m(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float) -> float:
    """Shortest path [m] for a point from a to b around the ball (c, r)."""
    ab = b - a
    t = float(np.clip(np.dot(c - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    if np.linalg.norm(a + t * ab - c) >= r:
        return float(np.linalg.norm(ab))
    la, lb = float(np.linalg.norm(a - c)), float(np.linalg.norm(b - c))
    theta = math.acos(float(np.clip(np.dot(a - c, b - c) / (la * lb), -1.0, 1.0)))
    return math.sqrt(la * la - r * r) + math.sqrt(lb * lb - r * r) + r * (theta - math.acos(r / la) - math.acos(r / lb))


def run_record(task: Task, path_m: np.ndarray, link_min_m: float, step_us: list[float], reason: str = "") -> dict:
    """One run's record from the EE positions path_m (k+1, 3) at DT_S."""
    path_m = np.asarray(path_m)
    dist = np.linalg.norm(path_m - task.target, axis=1)
    hit = np.nonzero(dist < REACH_TOLERANCE_M)[0]
    reached = hit.size > 0
    end = int(hit[0]) if reached else len(path_m) - 1
    seg = np.linalg.norm(np.diff(path_m[: end + 1], axis=0), axis=1)
    slow = (seg / DT_S < STALL_SPEED_M_S) & (dist[1: end + 1] > REACH_TOLERANCE_M)
    longest = run = 0
    for s in slow:
        run = run + 1 if s else 0
        longest = max(longest, run)
    ee_clear = min(min(o.distance_normal(x, k * DT_S)[0] for o in task.obstacles) for k, x in enumerate(path_m)) \
        if task.obstacles else math.inf
    straight = float(np.linalg.norm(task.target - task.start))
    single = len(task.obstacles) == 1 and task.obstacles[0].kind in ("point", "sphere") \
        and not task.obstacles[0].moving
    shortest = shortest_path_m(task.start, task.target, task.obstacles[0].center,
                               task.obstacles[0].radius + task.d_min) if single else None
    length = float(seg.sum())
    status = "reached" if reached else (reason or ("stalled" if longest * DT_S > STALL_TIME_S else "timeout"))
    return {"name": task.name, "seed": task.seed, "status": status, "reached": bool(reached),
            "time": float(end * DT_S) if reached else None, "path": length, "straight": straight,
            "straight_ratio": length / straight if reached else None,
            "shortest_path": shortest, "path_ratio": length / shortest if reached and shortest else None,
            "time_ratio": (end * DT_S) / (shortest / SPEED_CAP_M_S) if reached and shortest else None,
            "min_ee_clearance": float(ee_clear), "min_link_clearance": float(link_min_m),
            "longest_stall": float(longest * DT_S), "final_error": float(dist[end]),
            "max_ee_speed": float((seg / DT_S).max()) if seg.size else 0.0,
            "step_us_median": float(np.median(step_us)) if step_us else None, "steps": len(path_m) - 1}


def summary(peer: str, runs: list[dict]) -> dict:
    """The table's numbers over the runs."""
    ok = [r for r in runs if r["reached"]]

    def med(key: str) -> float | None:
        values = [r[key] for r in ok if r[key] is not None]
        return float(np.median(values)) if values else None

    return {"peer": peer, "runs": len(runs), "reached": len(ok),
            "statuses": {s: sum(r["status"] == s for r in runs) for s in sorted({r["status"] for r in runs})},
            "min_ee_clearance": min(r["min_ee_clearance"] for r in runs),
            "min_link_clearance": min(r["min_link_clearance"] for r in runs),
            "median_path_ratio": med("path_ratio"), "median_straight_ratio": med("straight_ratio"),
            "median_time_ratio": med("time_ratio"), "median_time": med("time"),
            "max_ee_speed": max(r["max_ee_speed"] for r in runs),
            "step_us": float(np.median([r["step_us_median"] for r in runs if r["step_us_median"] is not None]))}


def main(peer: str, run_one: Callable[[Robot, Task, argparse.Namespace], dict],
         add_arguments: Callable[[argparse.ArgumentParser], None] | None = None) -> dict:
    """The runners' command line: scenario files in, one JSON line per run and a SUMMARY line out."""
    parser = argparse.ArgumentParser(description=f"{peer} on armbug scenarios (JSON from `armbug scenario`)")
    parser.add_argument("scenarios", nargs="+", type=Path, help="scenario JSON files (one scenario or a list)")
    parser.add_argument("--robot", default="iiwa", choices=sorted(ROBOTS), help="a named robot (default iiwa)")
    parser.add_argument("--urdf", help="any fixed-base serial arm instead (with --ee-link; its URDF speed limits)")
    parser.add_argument("--ee-link", help="the end-effector link of --urdf (its frame origin is the EE point)")
    parser.add_argument("--link-clearance", type=float, default=0.05,
                        help="distance every link keeps from every obstacle [m] (default 0.05)")
    parser.add_argument("--max-time", type=float, default=MAX_TIME_S, help="simulated seconds per run")
    parser.add_argument("--out", type=Path, help="write {summary, runs} as JSON here")
    if add_arguments is not None:
        add_arguments(parser)
    args = parser.parse_args()
    if (args.urdf is None) != (args.ee_link is None):
        parser.error("--urdf and --ee-link go together")
    robot = Robot(str(Path(args.urdf).resolve()), args.ee_link, None) if args.urdf else ROBOTS[args.robot]()
    tasks = load_tasks(args.scenarios)
    runs = []
    for task in tasks:
        t0 = time.perf_counter()
        record = run_one(robot, task, args)
        record["wall_s"] = round(time.perf_counter() - t0, 3)
        runs.append(record)
        print(json.dumps(record), flush=True)
    result = dict(summary(peer, runs), link_clearance=args.link_clearance, robot=args.urdf or args.robot)
    print("SUMMARY " + json.dumps(result), flush=True)
    if args.out:
        args.out.write_text(json.dumps({"summary": result, "runs": runs}, indent=1))
    sys.stdout.flush()
    return result
