"""The cost of one `Avoider.step` (the part that matters in a real control loop), timed in the
same run as mink's differential-IK step on the same arm and scenarios, as a ratio.

    python benchmarks/avoider_step.py --controller dls|qp --suite seed|clutter [--steps 5000] [--json]

armbug: `Avoider(planner="boundary-following", controller=C).step(q)` along real trajectories
of a plain numpy loop (q += qd dt) from `solve_ik(start)`, seeds 0, 1, ... until --steps steps
are timed. mink 1.3 (the peer of the write-up's comparison, shared/peers/mink_runner.py): the
same URDF compiled by MuJoCo, one `mink.solve_ik` per step with the peer's limits (joint
position and velocity limits, a collision limit keeping the EE point d_min from each obstacle
and one keeping the links 1 cm from it) and the peer's servo target and 0.3 m/s cap, from
the same start; each obstacle of the suite becomes a MuJoCo geom (a point: a 1 mm ball).
The two alternate scenario by scenario, so that a drift of the machine's speed falls on both.

Each step is timed with time.perf_counter_ns; medians [us]. `parts` times the Avoider's
pieces in a second, instrumented pass (its own medians; they sum to a little less than the
step): `kinematics` (Pinocchio: joint placements, EE Jacobian, every capsule-obstacle
distance), `planner`, `self_rows` (the QP's self-clearance rows: the link meshes of the pairs
that may have come near, avoider.self_meshes), `controller` (input built, QP or DLS
solved) and, for the QP,
`qp_solve` (its daqp call alone, part of `controller`) and `daqp_internal` (daqp's own setup
+ solve time from its result: the C part of `qp_solve`). For the QP, `step_no_self_rows_us`
times a third Avoider in the same run, `self_collision=false` (its own trajectory). --json prints
one object: step_us, mink_step_us, ratio, step_no_self_rows_us, parts, steps, cores, loadavg_1min, and the setup.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from armbug.avoider import Avoider
from armbug.core.obstacles import BoxObstacle, Obstacle, SphereObstacle
from armbug.core.scenario import Scenario, make_scenario

DEFAULT_STEPS = 5000
MAX_STEPS_PER_SCENARIO = 2000
"""At most this many steps of one scenario (so that several scenarios are timed)."""
MINK_EE_RADIUS_M = 0.001
"""The peer's tiny sphere standing for the EE point (and for a point obstacle) [m]."""
MINK_LINK_CLEARANCE_M = 0.01
MINK_GAIN = 0.85
MINK_EE_DETECTION_M = 0.05
MINK_LINK_DETECTION_M = 0.1
MINK_SERVO_GAIN_1_S = 5.0
MINK_SPEED_CAP_M_S = 0.3
MINK_DAMPING = 1e-3


def avoider_steps(av: Avoider, scenario: Scenario, max_steps: int,
                  wrap: Callable[[Avoider], None] | None = None) -> list[int]:
    """Per-step costs [ns] of av.step along the numpy loop's trajectory."""
    av.reset(scenario.target, scenario.obstacles, np.zeros(av.num_joints))
    q = av.solve_ik(scenario.start)
    av.reset(scenario.target, scenario.obstacles, q)
    if wrap is not None:
        wrap(av)
    times = []
    clock = time.perf_counter_ns
    for _ in range(max_steps):
        t0 = clock()
        out = av.step(q)
        times.append(clock() - t0)
        if out.status is not None:
            break
        q = q + out.qd * av.dt
    return times


def instrument(parts: dict[str, list[int]]) -> Callable[[Avoider], None]:
    """A wrapper putting timers round the Avoider's kinematics, planner and controller."""
    def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any) -> Any:
            t0 = time.perf_counter_ns()
            out = fn(*args)
            parts[name].append(time.perf_counter_ns() - t0)
            return out
        return call

    def wrap(av: Avoider) -> None:
        av.arm.update = timed("kinematics", av.arm.update)  # type: ignore[method-assign]
        av.arm.self_rows = timed("self_rows", av.arm.self_rows)  # type: ignore[method-assign]
        av._planner.plan = timed("planner", av._planner.plan)
        av.controller.compute = timed("controller", av.controller.compute)  # type: ignore[method-assign]
        solver = getattr(av.controller, "_solver", None)
        if solver is not None:                     # the QP: its daqp call alone, inside `controller`
            solver.solve = timed("qp_solve", solver.solve)
        direct = getattr(solver, "_direct", None)
        if direct is not None:                     # daqp's C entry point called directly: its result's times
            solver.solve = _with_internal_time(solver.solve, direct, parts["daqp_internal"])
        elif solver is not None and hasattr(solver, "_daqp"):
            solver._daqp = _DaqpInternal(solver._daqp, parts["daqp_internal"])
    return wrap


def _with_internal_time(solve: Callable[..., Any], direct: Any, times: list[int]) -> Callable[..., Any]:
    """solve, keeping daqp's own setup + solve time [ns] of each call (daqp_direct's result)."""
    def call(*args: Any) -> Any:
        out = solve(*args)
        times.append(round(direct.last_times_s * 1e9))
        return out
    return call


class _DaqpInternal:
    """daqp with its own setup + solve time [ns] (its `info`) kept: the C floor of `qp_solve`."""

    def __init__(self, daqp: Any, times: list[int]) -> None:
        self._daqp, self._times = daqp, times

    def solve(self, *args: Any) -> Any:
        out = self._daqp.solve(*args)
        self._times.append(round((out[3]["setup_time"] + out[3]["solve_time"]) * 1e9))
        return out


class MinkPeer:
    """The peer's mink set-up on a scenario's obstacles."""

    def __init__(self, scenario: Scenario, q_start: np.ndarray) -> None:
        import mink
        import mujoco
        import pybullet_data

        root = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa")
        spec = mujoco.MjSpec.from_file(os.path.join(root, "model.urdf"))
        spec.meshdir = root
        link7 = spec.body("lbr_iiwa_link_7")
        link7.add_site(name="ee", pos=[0, 0, 0])
        link7.add_geom(name="ee_pt", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[MINK_EE_RADIUS_M, 0, 0])
        world = spec.worldbody
        for k, obstacle in enumerate(scenario.obstacles):
            _add_obstacle(world, mujoco, f"obs_{k}", obstacle, 0.0)
            _add_obstacle(world, mujoco, f"ball_{k}", obstacle, scenario.d_min - MINK_EE_RADIUS_M)
        model = spec.compile()
        links = [g for g in range(model.ngeom) if model.geom_bodyid[g] > 0
                 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
        obstacles = [f"obs_{k}" for k in range(len(scenario.obstacles))]
        balls = [f"ball_{k}" for k in range(len(scenario.obstacles))]
        names = [model.joint(j).name for j in range(model.njnt)]
        from armbug.core.iiwa import JOINT_SPEED_LIMIT_RAD_S

        self.limits = [
            mink.ConfigurationLimit(model),
            mink.VelocityLimit(model, dict(zip(names, JOINT_SPEED_LIMIT_RAD_S))),
            mink.CollisionAvoidanceLimit(model, [(["ee_pt"], balls)], gain=MINK_GAIN,
                                         minimum_distance_from_collisions=0.0,
                                         collision_detection_distance=MINK_EE_DETECTION_M),
            mink.CollisionAvoidanceLimit(model, [(links, obstacles)], gain=MINK_GAIN,
                                         minimum_distance_from_collisions=MINK_LINK_CLEARANCE_M,
                                         collision_detection_distance=MINK_LINK_DETECTION_M)]
        self.task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=0.0, lm_damping=MINK_DAMPING)
        self.cfg = mink.Configuration(model)
        self.cfg.update(q_start)
        self.model, self.mink, self.mujoco = model, mink, mujoco
        self.jac = np.zeros((3, model.nv))
        self.target = np.asarray(scenario.target, dtype=float)

    def steps(self, max_steps: int, dt: float) -> list[int]:
        """The peer's per-step costs [ns]: target update + solve_ik + cap, as mink_runner times it."""
        mink, mujoco, cfg, model = self.mink, self.mujoco, self.cfg, self.model
        site = model.site("ee").id
        times = []
        for _ in range(max_steps):
            p = cfg.get_transform_frame_to_world("ee", "site").translation()
            if np.linalg.norm(p - self.target) < 0.005:
                break
            t0 = time.perf_counter_ns()
            transform = cfg.get_transform_frame_to_world("ee", "site")
            v = MINK_SERVO_GAIN_1_S * (self.target - p)
            speed = np.linalg.norm(v)
            carrot = p + (v * (MINK_SPEED_CAP_M_S / speed) if speed > MINK_SPEED_CAP_M_S else v) * dt
            self.task.set_target(mink.SE3.from_rotation_and_translation(transform.rotation(), carrot))
            qd = mink.solve_ik(cfg, [self.task], dt, "daqp", damping=MINK_DAMPING, limits=self.limits)
            mujoco.mj_jacSite(model, cfg.data, self.jac, None, site)
            v_ee = np.linalg.norm(self.jac @ qd)
            if v_ee > MINK_SPEED_CAP_M_S:
                qd *= MINK_SPEED_CAP_M_S / v_ee
            times.append(time.perf_counter_ns() - t0)
            cfg.integrate_inplace(qd, dt)
        return times


def _add_obstacle(world: Any, mujoco: Any, name: str, obstacle: Obstacle, inflate_m: float) -> None:
    """The obstacle as a world geom, grown by inflate_m [m] (a box: its half extents)."""
    center = np.asarray(obstacle.center_world, dtype=float).tolist()
    if isinstance(obstacle, BoxObstacle):
        x, y, z, w = obstacle.quat_xyzw.tolist()
        world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=center, quat=[w, x, y, z],
                       size=(obstacle.half_extents_m + inflate_m).tolist())
    else:
        radius = obstacle.radius_m if isinstance(obstacle, SphereObstacle) else MINK_EE_RADIUS_M
        world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=center,
                       size=[radius + inflate_m, 0, 0])


def run(controller: str, suite: str, steps: int) -> dict[str, Any]:
    """Alternate scenario by scenario until both have `steps` timed steps; medians [us]."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    ours: list[int] = []
    peer: list[int] = []
    off: list[int] = []
    parts: dict[str, list[int]] = {"kinematics": [], "planner": [], "self_rows": [], "controller": [],
                                   "qp_solve": [], "daqp_internal": []}
    seed = 0
    while len(ours) < steps or len(peer) < steps:
        scenario = make_scenario(suite, seed)
        av = Avoider(controller=controller, d_min=scenario.d_min, seed=seed)
        if len(ours) < steps:
            ours += avoider_steps(av, scenario, MAX_STEPS_PER_SCENARIO)
            avoider_steps(av, scenario, MAX_STEPS_PER_SCENARIO, instrument(parts))
            if controller == "qp":                 # the same-run A/B: the QP without its self rows
                off += avoider_steps(Avoider(controller=controller, d_min=scenario.d_min, seed=seed,
                                             controller_params={"self_collision": False}),
                                     scenario, MAX_STEPS_PER_SCENARIO)
        if len(peer) < steps:
            q_start = av.solve_ik(scenario.start, clear=False)
            peer += MinkPeer(scenario, q_start).steps(MAX_STEPS_PER_SCENARIO, av.dt)
        seed += 1
    step_us = statistics.median(ours) / 1000.0
    mink_us = statistics.median(peer) / 1000.0
    return {"step_us": step_us, "mink_step_us": mink_us, "ratio": step_us / mink_us,
            "step_no_self_rows_us": statistics.median(off) / 1000.0 if off else None,
            "parts": {k: statistics.median(v) / 1000.0 for k, v in parts.items() if v},
            "steps": len(ours), "mink_steps": len(peer), "scenarios": seed,
            "controller": controller, "suite": suite, "planner": "boundary-following",
            "cores": os.cpu_count() or 1, "loadavg_1min": load}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", choices=("dls", "qp"), default="qp")
    parser.add_argument("--suite", choices=("seed", "clutter"), default="seed")
    parser.add_argument("--steps", type=int, default=DEFAULT_STEPS, help="timed steps of each (>= 1)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    result = run(args.controller, args.suite, args.steps)
    if args.json:
        print(json.dumps(result))
        return
    print(f"Avoider.step ({args.controller}, {args.suite}): {result['step_us']:.1f} us median over "
          f"{result['steps']} steps; mink's step {result['mink_step_us']:.1f} us; ratio {result['ratio']:.3f}")
    print("parts [us]: " + ", ".join(f"{k} {v:.1f}" for k, v in result["parts"].items()))
    print(f"cores: {result['cores']}, load (1 min) before: {result['loadavg_1min']}")


if __name__ == "__main__":
    main()
