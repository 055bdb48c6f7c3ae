"""Hidden scenarios for the named arms, drawn from a seed (not from a suite), and a probe of them.

Start and target are the EE points of two random configurations within SPAN_RAD of the arm's
home posture (PyBullet's own forward kinematics, in a fresh client); a ball sits near the middle
of the line (BALL_OFFSET_M off it), clear of the arm at both configurations by the arm clearance
+ CLEAR_MARGIN_M. Optionally a pose target: the start's EE orientation turned about world z
(`--turn-deg`), or the target configuration's own (`--target-pose`). tests/test_replay_hidden.py
replays such trials; this script runs a few and prints each one's status and errors:

    python benchmarks/hidden_trials.py --robot panda[,xarm6,iiwa] --seeds 9101,9102 | FIRST:COUNT
        [--turn-deg 30 | --target-pose] [--planner boundary-following] [--sim kinematic] [--max-time 12]
        [--orientation-weight W]

Each trial's line, then per arm a summary: reached, reached with the final orientation error
<= 1 deg replayed (PyBullet forward kinematics of the last recorded q in a fresh client, against
the drawn quaternion), pose goals found, trials a pose finish planned in (supervisors/pose_finish.py),
collisions, smallest link and self clearances.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import pybullet as pb

from armbug.core.robot_spec import named_robot
from armbug.core.scenario import Scenario
from armbug.robots.urdf_files import loadable_urdf

SPAN_RAD = 0.5
"""Start and target configurations: home +- this on every joint [rad]."""
MIN_SEPARATION_M = 0.3
BALL_RADIUS_M = 0.03
BALL_OFFSET_M = 0.03
"""The ball's centre: the line's midpoint moved this far [m] off the line (not head-on)."""
D_MIN_M = 0.1
ARM_CLEARANCE_M = 0.05
CLEAR_MARGIN_M = 0.03
"""The ball keeps the arm clearance + this [m] from every link at the drawn start and target
configurations (the trial's IK, pulled towards home, lands near them)."""


def hidden_scenario(name: str, seed: int, turn_deg: float | None = None,
                    target_pose: bool = False) -> dict[str, object]:
    """A scenario for `name` drawn from `seed` (the module docstring); `turn_deg`: a pose target, the
    start's EE orientation turned this much about world z; `target_pose`: the target configuration's own."""
    spec = named_robot(name)
    rng = np.random.default_rng(seed)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)

        def ee(q: np.ndarray) -> tuple[np.ndarray, list[float]]:
            for j, v in zip(spec.joint_indices, q):
                pb.resetJointState(body, j, float(v), physicsClientId=cid)
            state = pb.getLinkState(body, spec.ee_link_index, computeForwardKinematics=True, physicsClientId=cid)
            return np.array(state[4]), list(state[5])

        ball = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=BALL_RADIUS_M,
                                                                physicsClientId=cid), physicsClientId=cid)

        def arm_clearance(q: np.ndarray, center: np.ndarray) -> float:
            ee(q)
            pb.resetBasePositionAndOrientation(ball, center.tolist(), [0, 0, 0, 1], physicsClientId=cid)
            found = pb.getClosestPoints(body, ball, 1.0, physicsClientId=cid)
            return min([1.0, *[c[8] for c in found if c[3] >= 0]])

        while True:
            q_s, q_t = (np.clip(spec.home_q_rad + rng.uniform(-SPAN_RAD, SPAN_RAD, spec.num_joints),
                                spec.joint_lower_rad, spec.joint_upper_rad) for _ in range(2))
            (start, start_orientation), (target, target_orientation) = ee(q_s), ee(q_t)
            if np.linalg.norm(target - start) < MIN_SEPARATION_M or min(start[2], target[2]) < 0.2:
                continue
            line = (target - start) / np.linalg.norm(target - start)
            side = np.cross(line, [0.0, 0.0, 1.0])
            side /= np.linalg.norm(side)
            center = 0.5 * (start + target) + BALL_OFFSET_M * side
            if min(arm_clearance(q_s, center), arm_clearance(q_t, center)) >= ARM_CLEARANCE_M + CLEAR_MARGIN_M:
                break
    finally:
        pb.disconnect(physicsClientId=cid)
    scenario: dict[str, object] = {
        "name": f"hidden-{name}-{seed}", "seed": seed, "start": start.tolist(), "target": target.tolist(),
        "d_min": D_MIN_M, "obstacles": [{"type": "sphere", "center": center.tolist(), "radius": BALL_RADIUS_M}]}
    if turn_deg is not None:                  # the start's EE orientation turned about the world z axis
        half = 0.5 * np.radians(turn_deg)
        turn = [0.0, 0.0, float(np.sin(half)), float(np.cos(half))]
        scenario["target_orientation"] = list(pb.multiplyTransforms([0, 0, 0], turn, [0, 0, 0], start_orientation)[1])
    elif target_pose:
        scenario["target_orientation"] = target_orientation
    return scenario



def replayed_ee_pose(name: str, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The EE link's frame origin [m] (3,) and orientation quaternion [x, y, z, w] at q [rad], from
    PyBullet's forward kinematics in a fresh client (an independent reading, not the trial's)."""
    spec = named_robot(name)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(loadable_urdf(spec), useFixedBase=True, physicsClientId=cid)
        for j, v in zip(spec.joint_indices, q_rad):
            pb.resetJointState(body, j, float(v), physicsClientId=cid)
        state = pb.getLinkState(body, spec.ee_link_index, computeForwardKinematics=True, physicsClientId=cid)
        return np.array(state[4]), np.array(state[5])
    finally:
        pb.disconnect(physicsClientId=cid)


def replayed_orientation_error_deg(name: str, q_rad: np.ndarray, target_xyzw: list[float]) -> float:
    """The EE's orientation error [deg] at q [rad], from `replayed_ee_pose` (the replay check of a
    pose target: not the trial's own reading)."""
    from armbug.core.orientation import orientation_error_deg

    return orientation_error_deg(replayed_ee_pose(name, q_rad)[1], np.array(target_xyzw))


def seed_list(text: str) -> list[int]:
    """"9101,9102" or "FIRST:COUNT"."""
    if ":" in text:
        first, count = (int(v) for v in text.split(":"))
        return list(range(first, first + count))
    return [int(s) for s in text.split(",")]


def main() -> None:
    from armbug.trial import run_trial

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda", help="one arm or a comma-separated list")
    parser.add_argument("--seeds", default="9101,9102,9103,9104", help="S1,S2,... or FIRST:COUNT")
    parser.add_argument("--turn-deg", type=float, default=None)
    parser.add_argument("--target-pose", action="store_true")
    parser.add_argument("--planner", default="boundary-following")
    parser.add_argument("--sim", default="kinematic")
    parser.add_argument("--max-time", type=float, default=12.0)
    parser.add_argument("--orientation-weight", type=float, default=None)
    args = parser.parse_args()
    params: dict[str, object] = {"arm_clearance": ARM_CLEARANCE_M}
    if args.orientation_weight is not None:
        params["orientation_weight"] = args.orientation_weight
    for robot in args.robot.split(","):
        rows = []
        for seed in seed_list(args.seeds):
            drawn = hidden_scenario(robot, seed, args.turn_deg, args.target_pose)
            scenario = Scenario.from_dict(drawn)
            result = run_trial(scenario, planner=args.planner, controller="qp", sim=args.sim, robot=robot,
                               controller_params=params, max_time=args.max_time)
            m = result.metrics
            row = {"robot": robot, "seed": seed, "status": result.status, "time_s": m.get("time"),
                   "final_error_m": m.get("final_error"),
                   "final_orientation_error_deg": m.get("final_orientation_error_deg"),
                   "pose_goal_found": m.get("pose_goal_found"), "pose_finish_plans": m.get("pose_finish_plans"),
                   "min_clearance_arm": m["min_clearance_arm"], "min_self_clearance": m["min_self_clearance"]}
            if "target_orientation" in drawn:
                row["replayed_orientation_error_deg"] = replayed_orientation_error_deg(
                    robot, result.trajectory.q[-1], drawn["target_orientation"])        # type: ignore[arg-type]
            rows.append(row)
            print(json.dumps(row), flush=True)
        within = [r for r in rows if (r.get("replayed_orientation_error_deg") or 0.0) <= 1.0
                  and r["status"] == "reached"]
        print(json.dumps({"robot": robot, "planner": args.planner, "trials": len(rows), "reached": sum(
            r["status"] == "reached" for r in rows), "reached_and_orientation_le_1deg_replayed": len(within),
            "pose_goal_found": sum(bool(r["pose_goal_found"]) for r in rows),
            "pose_finish_trials": sum(bool(r["pose_finish_plans"]) for r in rows),
            "collisions": sum(r["status"] == "collision" for r in rows),
            "min_clearance_arm": min(r["min_clearance_arm"] for r in rows),
            "min_self_clearance": min(r["min_self_clearance"] for r in rows)}), flush=True)


if __name__ == "__main__":
    main()
