"""Peer: NEO (Haviland & Corke 2021, "NEO: a novel expeditious optimisation algorithm for
reactive motion control of manipulators"), as the Robotics Toolbox for Python implements its
parts, on armbug scenarios.

    python benchmarks/peers/neo_runner.py SCENARIOS.json [...] [--robot iiwa | --urdf URDF --ee-link LINK]
        [--link-clearance 0.05] [--out neo.json]

The arm is `roboticstoolbox.Robot.URDF` of the same URDF; obstacles become spatialgeometry
shapes (a point a 1 mm ball). Every control step (1/240 s, kinematic: q += qd dt), the QP of
rtb's `examples/neo.py`, position only (the task here has no orientation): variables
[qd (n), slack (3)],

    min  1/2 [qd; s]^T diag(lambda I_n, I_3 / e) [qd; s] - J_m^T qd
    s.t. J_v qd + s = v_des                     (v_des: peer_task.servo, capped at 0.3 m/s)
         rtb's joint velocity damper (ps 0.05 rad, pi 0.9 rad)
         rtb's link_collision_damper per obstacle (influence 0.3 m, stop at --link-clearance, gain 1)
         the same damper for the EE point and d_min (NEO has no EE-point rule; the task needs one)
         -qd_max <= qd <= qd_max, -10 <= s <= 10,

with lambda = 0.01, e the position error [m], J_m rtb's manipulability Jacobian (translational),
solved by qpsolvers with daqp; then the Cartesian cap. The record's clearances are measured
apart from the constraints: the EE's analytically (peer_task), the links' with
spatialgeometry's `closest_point` (coal).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import qpsolvers
import roboticstoolbox as rtb
import spatialgeometry as sg
import spatialmath as sm
from peer_task import (
    DT_S,
    POINT_RADIUS_M,
    REACH_TOLERANCE_M,
    SPEED_CAP_M_S,
    Obstacle,
    Robot,
    Task,
    main,
    run_record,
    servo,
    start_configuration,
)

JOINT_DAMPING_GAIN = 0.01
"""lambda: the joint-velocity weight of NEO's objective (rtb's example)."""
JOINT_STOP_RAD, JOINT_INFLUENCE_RAD = 0.05, 0.9
"""rtb's joint velocity damper: stop and influence angles [rad] (rtb's example)."""
COLLISION_INFLUENCE_M, COLLISION_GAIN = 0.3, 1.0
"""rtb's link collision damper: influence distance [m] and gain (rtb's example)."""
SLACK_BOUND_M_S = 10.0
"""Bounds of the task slack (rtb's example)."""
MIN_ERROR_M = 1e-6
"""The slack weight 1/e with e floored here [m]."""
LINK_SEARCH_M = 1.0
"""closest_point's search distance for the recorded link clearance [m]."""


def shape(o: Obstacle, t_s: float) -> sg.Shape:
    """The obstacle as a spatialgeometry shape at time t [s], with its velocity at t as the shape's
    spatial velocity `v`: NEO's obstacle-velocity term (rtb's link damper adds n^T v)."""
    pose = sm.SE3(*o.center_at(t_s))
    if o.kind == "box":
        matrix = np.eye(4)
        matrix[:3, :3], matrix[:3, 3] = o.rotation(), o.center_at(t_s)
        out: sg.Shape = sg.Cuboid(scale=list(2 * o.half_extents), pose=sm.SE3(matrix, check=False))
    else:
        out = sg.Sphere(radius=o.radius if o.kind == "sphere" else POINT_RADIUS_M, pose=pose)
    out.v = np.r_[o.velocity_at(t_s), 0.0, 0.0, 0.0]
    return out


def pose_arm(arm: rtb.Robot, q: np.ndarray) -> None:
    """Set q and move the links' collision shapes there (rtb's damper reads the shapes' poses)."""
    arm.q = q
    arm._update_link_tf(q)
    arm.update()


def ee_damper(arm: rtb.Robot, q: np.ndarray, x: np.ndarray, task: Task, jac_v: np.ndarray,
              t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """NEO's velocity damper for the EE point and d_min: rows A qd <= b."""
    rows, bounds = [], []
    for o in task.obstacles:
        d, n = o.distance_normal(x, t_s)
        influence = task.d_min + COLLISION_INFLUENCE_M
        if d < influence:                  # d' = n (J qd - v_obs) >= -gain (d - d_min) / (d_i - d_min)
            rows.append(-n @ jac_v)
            bounds.append(COLLISION_GAIN * (d - task.d_min) / (influence - task.d_min) - n @ o.velocity_at(t_s))
    return np.array(rows).reshape(-1, jac_v.shape[1]), np.array(bounds)


def run_one(robot: Robot, task: Task, args: argparse.Namespace) -> dict:
    """One scenario with NEO; the run's record."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        arm = getattr(rtb.models, robot.rtb_model)() if robot.rtb_model else rtb.Robot.URDF(robot.urdf)
    n = arm.n
    ee = arm.link_dict[robot.ee_link]
    start_link = next(link for link in arm.links if link.isjoint)
    qd_max = np.asarray(robot.qd_max_rad_s) if robot.qd_max_rad_s is not None else np.array(
        [link.qdlim if getattr(link, "qdlim", None) is not None else np.inf for link in arm.links if link.isjoint])
    q = np.asarray(start_configuration(robot, task)[:n], float)
    x = arm.fkine(q, end=ee).t
    if np.linalg.norm(x - task.start) > 1e-3:
        off = float(np.linalg.norm(x - task.start))
        raise SystemExit(f"neo: {task.name}: the start configuration puts the EE {off:.4f} m "
                         "from the start (rtb's kinematics and the start IK disagree)")
    path, step_us, link_min, reason = [x], [], np.inf, ""
    for k in range(int(args.max_time / DT_S)):
        x = path[-1]
        if np.linalg.norm(x - task.target) < REACH_TOLERANCE_M:
            break
        t_s = k * DT_S
        t0 = time.perf_counter()
        pose_arm(arm, q)
        shapes = [shape(o, t_s) for o in task.obstacles]
        v = servo(x, task.target)
        error = max(float(np.linalg.norm(task.target - x)), MIN_ERROR_M)
        jac_v = arm.jacob0(q, end=ee)[:3]                                   # (3, n)
        objective = np.eye(n + 3)
        objective[:n, :n] *= JOINT_DAMPING_GAIN
        objective[n:, n:] = np.eye(3) / error
        linear = np.r_[-arm.jacobm(q, end=ee, axes="trans").reshape(n), np.zeros(3)]
        a_eq, b_eq = np.c_[jac_v, np.eye(3)], v
        a_in, b_in = np.zeros((n + 3, n + 3)), np.zeros(n + 3)
        a_in[:n, :n], b_in[:n] = arm.joint_velocity_damper(q, ps=JOINT_STOP_RAD, pi=JOINT_INFLUENCE_RAD, n=n)
        for s in shapes:
            c_a, c_b = arm.link_collision_damper(s, q, COLLISION_INFLUENCE_M, args.link_clearance, COLLISION_GAIN,
                                                 start=start_link, end=ee)
            if c_a is not None and c_b is not None:
                a_in = np.r_[a_in, np.c_[c_a, np.zeros((c_a.shape[0], 3))]]
                b_in = np.r_[b_in, c_b]
        e_a, e_b = ee_damper(arm, q, x, task, jac_v, t_s)
        a_in = np.r_[a_in, np.c_[e_a, np.zeros((e_a.shape[0], 3))]]
        b_in = np.r_[b_in, e_b]
        bound = np.r_[qd_max, SLACK_BOUND_M_S * np.ones(3)]
        solution = qpsolvers.solve_qp(objective, linear, a_in, b_in, a_eq, b_eq, lb=-bound, ub=bound, solver="daqp")
        if solution is None:
            reason = "no_solution"
            break
        qd = solution[:n]
        speed = float(np.linalg.norm(jac_v @ qd))
        if speed > SPEED_CAP_M_S:
            qd = qd * (SPEED_CAP_M_S / speed)
        step_us.append((time.perf_counter() - t0) * 1e6)
        q = q + qd * DT_S
        path.append(arm.fkine(q, end=ee).t)
        pose_arm(arm, q)
        for s, o in zip(shapes, task.obstacles):
            for link in arm.links:
                for col in link.collision if link.isjoint else ():
                    d, _, _ = col.closest_point(s, LINK_SEARCH_M)
                    if d is not None:
                        link_min = min(link_min, d + (POINT_RADIUS_M if o.kind == "point" else 0.0))
    return run_record(task, np.array(path), link_min, step_us, reason)


if __name__ == "__main__":
    main("NEO", run_one)
