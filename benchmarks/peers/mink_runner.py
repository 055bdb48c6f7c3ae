"""Peer: mink (differential IK as a QP on MuJoCo, daqp) on armbug scenarios.

    python benchmarks/peers/mink_runner.py SCENARIOS.json [...] [--robot iiwa | --urdf URDF --ee-link LINK]
        [--link-clearance 0.05] [--out mink.json]

The arm's URDF is compiled by MuJoCo; each obstacle becomes a world geom (a point a 1 mm ball,
a sphere, a box with its orientation; a moving obstacle's geom -- constant velocity, path or
sweep -- is moved to its position every step; mink's collision limit knows positions only). Every
control step (1/240 s): a position-only frame target one step along the capped servo
(peer_task.servo), `mink.solve_ik` with the configuration limit, the joint speed limits, and
two collision limits -- the end-effector point (a 1 mm ball) keeps d_min from every obstacle,
every link mesh keeps `--link-clearance` -- then the Cartesian cap and q += qd dt (a kinematic
simulation). The clearances in the record are measured apart from the limits: the EE's
analytically (peer_task), the links' with `mujoco.mj_geomDistance`. `step_us` is the median
cost of one control step (target update + solve_ik + cap).
"""

from __future__ import annotations

import argparse
import os
import time

import mink
import mujoco
import numpy as np
from peer_task import (
    DT_S,
    POINT_RADIUS_M,
    REACH_TOLERANCE_M,
    SPEED_CAP_M_S,
    Robot,
    Task,
    main,
    run_record,
    servo,
    standalone_urdf,
    start_configuration,
)

EE_BALL_RADIUS_M = 0.001
"""The EE point as a ball this small for mink's collision limit."""
LIMIT_GAIN = 0.85
"""mink's collision-limit gain (its default)."""
DETECTION_MARGIN_M = 0.1
"""A collision pair enters the QP within its minimum distance + this [m]."""
IK_DAMPING = 1e-3
"""mink.solve_ik's Levenberg-Marquardt damping (and the frame task's)."""
MAX_MESH_DISTANCE_M = 1.0
"""mj_geomDistance's search distance [m] for the recorded link clearance."""


def build_model(robot: Robot, task: Task) -> tuple[mujoco.MjModel, list[int], list[int]]:
    """The arm with an `ee` site and ball on the EE link, and the obstacles; (model, link geoms, obstacle geoms)."""
    urdf = standalone_urdf(robot)                    # package:// meshes and a gripper's fingers
    spec = mujoco.MjSpec.from_file(urdf)
    spec.meshdir = os.path.dirname(robot.urdf)
    ee = spec.body(robot.ee_link)
    ee.add_site(name="ee", pos=[0, 0, 0])
    ee.add_geom(name="ee_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[EE_BALL_RADIUS_M, 0, 0])
    for k, o in enumerate(task.obstacles):
        if o.kind == "box":
            x, y, z, w = o.quaternion_xyzw if o.quaternion_xyzw is not None else (0.0, 0.0, 0.0, 1.0)
            spec.worldbody.add_geom(name=f"obs{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(o.half_extents),
                                    pos=list(o.center), quat=[w, x, y, z])
        else:
            radius = o.radius if o.kind == "sphere" else POINT_RADIUS_M
            spec.worldbody.add_geom(name=f"obs{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
                                    pos=list(o.center))
    model = spec.compile()
    obstacles = [model.geom(f"obs{k}").id for k in range(len(task.obstacles))]
    links = [g for g in range(model.ngeom)
             if model.geom_bodyid[g] > 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    return model, links, obstacles


def run_one(robot: Robot, task: Task, args: argparse.Namespace) -> dict:
    """One scenario with mink; the run's record."""
    model, links, obstacles = build_model(robot, task)
    cfg = mink.Configuration(model)
    cfg.update(start_configuration(robot, task)[: model.nq])
    names = [model.joint(j).name for j in range(model.njnt)]
    limits = [mink.ConfigurationLimit(model)]
    if robot.qd_max_rad_s is not None:
        limits.append(mink.VelocityLimit(model, dict(zip(names, robot.qd_max_rad_s))))
    if obstacles:
        limits += [
            mink.CollisionAvoidanceLimit(model, [(["ee_ball"], obstacles)], gain=LIMIT_GAIN,
                                         minimum_distance_from_collisions=task.d_min - EE_BALL_RADIUS_M,
                                         collision_detection_distance=task.d_min + DETECTION_MARGIN_M),
            mink.CollisionAvoidanceLimit(model, [(links, obstacles)], gain=LIMIT_GAIN,
                                         minimum_distance_from_collisions=args.link_clearance,
                                         collision_detection_distance=args.link_clearance + DETECTION_MARGIN_M),
        ]
    frame = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=0.0, lm_damping=IK_DAMPING)
    path = [cfg.get_transform_frame_to_world("ee", "site").translation()]
    if np.linalg.norm(path[0] - task.start) > 1e-3:
        off = float(np.linalg.norm(path[0] - task.start))
        raise SystemExit(f"mink: {task.name}: the start configuration puts the EE {off:.4f} "
                         "m from the start (MuJoCo's kinematics and the start IK disagree)")
    jac = np.zeros((3, model.nv))
    fromto = np.zeros(6)
    link_min, step_us, reason = np.inf, [], ""
    ee_site = model.site("ee").id
    for k in range(int(args.max_time / DT_S)):
        x = path[-1]
        if np.linalg.norm(x - task.target) < REACH_TOLERANCE_M:
            break
        t0 = time.perf_counter()
        for g, o in zip(obstacles, task.obstacles):
            if o.moving:
                model.geom_pos[g] = o.center_at(k * DT_S)
        pose = cfg.get_transform_frame_to_world("ee", "site")
        carrot = x + servo(x, task.target) * DT_S
        frame.set_target(mink.SE3.from_rotation_and_translation(pose.rotation(), carrot))
        try:
            qd = mink.solve_ik(cfg, [frame], DT_S, "daqp", damping=IK_DAMPING, limits=limits)
        except Exception as exc:  # daqp's NoSolutionFound and kin: the run ends, the peer's answer recorded
            reason = f"no_solution ({type(exc).__name__})"
            break
        mujoco.mj_jacSite(model, cfg.data, jac, None, ee_site)
        speed = float(np.linalg.norm(jac @ qd))
        if speed > SPEED_CAP_M_S:          # the hard Cartesian cap (scaling keeps the limits feasible)
            qd *= SPEED_CAP_M_S / speed
        step_us.append((time.perf_counter() - t0) * 1e6)
        cfg.integrate_inplace(qd, DT_S)
        path.append(cfg.get_transform_frame_to_world("ee", "site").translation())
        for g in links:
            for h, o in zip(obstacles, task.obstacles):
                d = mujoco.mj_geomDistance(model, cfg.data, g, h, MAX_MESH_DISTANCE_M, fromto)
                link_min = min(link_min, d + (POINT_RADIUS_M if o.kind == "point" else 0.0))
    return run_record(task, np.array(path), link_min, step_us, reason)


if __name__ == "__main__":
    main("mink", run_one)
