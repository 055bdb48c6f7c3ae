"""The trial runner: scenario -> planner -> controller -> simulation -> record, until a stop.

Stops on `reached` (|x - x_target| <= 5 mm), `timeout` (30 s simulated), `deadlock` (EE
slower than 1 mm/s for more than 2 s away from the goal) or `collision` (any robot link
touches an obstacle's PyBullet body -- a point obstacle stands in as a 2 mm ball -- and the
same test for the point robot).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import __version__
from .control import ControlInput, make_controller
from .errors import InputError
from .ik import raise_arm_clearance, solve_position_ik
from .metrics import trial_metrics
from .planners import MODE_NAMES, PlannerOutput, make_planner
from .scenario import Scenario
from .sensing import FILTER_TIME_S, NoisySensor
from .sim import POINT_BODY_RADIUS_M, SIM_MODES, ArmSimulation, PointSimulation, Simulation
from .trajectory import Trajectory, TrajectoryRecorder

GOAL_TOLERANCE_M = 0.005
MAX_TIME_S = 30.0
DEADLOCK_SPEED_M_S = 0.001
DEADLOCK_TIME_S = 2.0
STATUSES = ("reached", "timeout", "deadlock", "collision")

StepObserver = Callable[[float, np.ndarray, PlannerOutput], None]


@dataclass(frozen=True)
class TrialConfig:
    """Everything besides the scenario that determines a trial."""

    planner: str = "boundary-following"
    controller: str = "dls"
    sim: str = "dynamic"
    planner_params: dict[str, Any] = field(default_factory=dict)
    controller_params: dict[str, Any] = field(default_factory=dict)
    noise: float = 0.0            # sensing noise sigma [m] on EE and obstacle positions
    max_time: float = MAX_TIME_S  # [s]
    deadlock_time: float = DEADLOCK_TIME_S  # [s] of standstill that ends a trial; inf: never
    sensing_filter: float = FILTER_TIME_S   # tau [s] of the noisy-sensing filter; 0: raw measurements

    def __post_init__(self) -> None:
        if self.sim not in SIM_MODES:
            raise InputError("sim", f"unknown sim {self.sim!r}; use one of {list(SIM_MODES)}")
        if not (isinstance(self.noise, (int, float)) and math.isfinite(self.noise) and self.noise >= 0):
            raise InputError("noise", f"must be a finite number >= 0 [m], got {self.noise!r}")
        if not (math.isfinite(self.max_time) and self.max_time > 0):
            raise InputError("max_time", f"must be a finite number > 0 [s], got {self.max_time!r}")
        if not (math.isfinite(self.sensing_filter) and self.sensing_filter >= 0):
            raise InputError("sensing_filter", f"must be a finite number >= 0 [s], got {self.sensing_filter!r}")
        if not self.deadlock_time > 0:
            raise InputError("deadlock_time", f"must be > 0 [s] (inf: never), got {self.deadlock_time!r}")


@dataclass
class TrialResult:
    status: str
    metrics: dict[str, Any]
    trajectory: Trajectory
    scenario: Scenario
    config: TrialConfig
    seed: int
    q_start: np.ndarray | None = None
    q_target: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        """The contents of result.json."""
        out: dict[str, Any] = {
            "status": self.status, "planner": self.config.planner,
            "controller": self.config.controller if self.config.sim != "point" else None,
            "sim": self.config.sim, "scenario": self.scenario.name, "seed": self.seed,
            "noise": self.config.noise, "planner_params": dict(self.config.planner_params),
            "controller_params": dict(self.config.controller_params),
        }
        out.update(self.metrics)
        out["modes"] = {str(k): v for k, v in MODE_NAMES.items()}
        out["q_start"] = None if self.q_start is None else self.q_start.tolist()
        out["q_target"] = None if self.q_target is None else self.q_target.tolist()
        out["version"] = __version__
        return out

    def summary_line(self) -> str:
        m = self.metrics
        ratio = "n/a" if m["path_ratio"] is None else f"{m['path_ratio']:.3f}"
        arm = "n/a" if m["min_clearance_arm"] is None else f"{m['min_clearance_arm']:.3f} m"
        return (f"{self.scenario.name} {self.config.planner} [{self.config.sim}]: {self.status} in "
                f"{m['time']:.2f} s, path ratio {ratio}, min clearance EE {m['min_clearance_ee']:.3f} m, "
                f"arm {arm}, {m['mode_switches']} mode switches")


def _make_sim(scenario: Scenario, config: TrialConfig, gui: bool,
              start_clearance_m: float | None) -> tuple[Simulation, np.ndarray | None, np.ndarray | None]:
    if config.sim == "point":
        return PointSimulation(scenario.obstacles, scenario.start), None, None
    sim = ArmSimulation(scenario.obstacles, config.sim, gui=gui)
    try:
        q_target = solve_position_ik(sim, scenario.target, "target")
        q_start = solve_position_ik(sim, scenario.start, "start")
        if start_clearance_m is not None:
            q_start = raise_arm_clearance(sim, q_start, scenario.start, start_clearance_m)
    except Exception:
        sim.close()
        raise
    sim.reset(q_start)
    return sim, q_start, q_target


def run_trial(scenario: Scenario, planner: str = "boundary-following", sim: str = "dynamic",
              controller: str = "dls", planner_params: dict[str, Any] | None = None,
              controller_params: dict[str, Any] | None = None, noise: float = 0.0,
              max_time: float = MAX_TIME_S, deadlock_time: float = DEADLOCK_TIME_S,
              seed: int | None = None, gui: bool = False, on_step: StepObserver | None = None) -> TrialResult:
    """Run one trial. `seed` (default: the scenario's, else 0) seeds every random choice."""
    config = TrialConfig(planner=planner, controller=controller, sim=sim,
                         planner_params=dict(planner_params or {}),
                         controller_params=dict(controller_params or {}), noise=float(noise),
                         max_time=float(max_time), deadlock_time=float(deadlock_time))
    return run_trial_config(scenario, config, seed=seed, gui=gui, on_step=on_step)


def run_trial_config(scenario: Scenario, config: TrialConfig, seed: int | None = None,
                     gui: bool = False, on_step: StepObserver | None = None) -> TrialResult:
    """`run_trial` with a prepared TrialConfig."""
    trial_seed = seed if seed is not None else (scenario.seed if scenario.seed is not None else 0)
    planner_rng, noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(trial_seed).spawn(2))
    plan = make_planner(config.planner, scenario.target, scenario.d_min, config.planner_params)
    plan.reset(planner_rng)
    ctrl = make_controller(config.controller, config.controller_params)
    simulation, q_start, q_target = _make_sim(scenario, config, gui, ctrl.start_clearance_m())
    drawer = None
    if gui:
        from .viz.debug import DebugDrawer
        drawer = DebugDrawer(simulation, scenario)
    try:
        status, traj, safe_stop_reason = _loop(simulation, plan, ctrl, scenario, config, noise_rng, drawer, on_step)
    finally:
        simulation.close()
    metrics = trial_metrics(traj, scenario, GOAL_TOLERANCE_M, plan.params.max_speed)
    metrics.update(_controller_metrics(ctrl, traj, safe_stop_reason))
    return TrialResult(status=status, metrics=metrics, trajectory=traj, scenario=scenario,
                       config=config, seed=trial_seed, q_start=q_start, q_target=q_target)


def _controller_metrics(ctrl: Any, traj: Trajectory, safe_stop_reason: str) -> dict[str, Any]:
    """What the controller had to do: safe stops (and the first one's reason), QP solve time."""
    times = getattr(ctrl, "solve_times_s", None)
    return {"safe_stops": int(np.count_nonzero(traj.safe_stop)),
            "safe_stop_reason": safe_stop_reason or None,
            "qp_solve_us_median": float(np.median(times) * 1e6) if times else None}


def _loop(sim: Simulation, planner: Any, controller: Any, scenario: Scenario, config: TrialConfig,
          noise_rng: np.random.Generator, drawer: Any,
          on_step: StepObserver | None) -> tuple[str, Trajectory, str]:
    dt = sim.timestep_s
    max_steps = int(math.ceil(config.max_time / dt)) + 1
    rec = TrajectoryRecorder(max_steps, sim.num_joints, len(sim.obstacles))
    wants_proximity = controller.needs_proximity
    proximity_radius = controller.proximity_radius_m()
    goal = scenario.target
    is_arm = sim.num_joints > 0
    sensor = NoisySensor(config.noise, noise_rng, dt, config.sensing_filter) if config.noise > 0.0 else None
    # A touch is contact with the obstacle's PyBullet body: a point stands in as a 2 mm ball.
    contact_m = [o.body_surface_offset_m(POINT_BODY_RADIUS_M) for o in sim.obstacles]
    slow_time = 0.0
    x_prev = None
    status = "timeout"
    safe_stop_reason = ""
    wall_start = time.perf_counter()
    for i in range(max_steps):
        x = sim.ee_position_world()
        obstacles = sim.obstacles
        ee_clearances = [o.distance_and_normal(x) for o in obstacles]
        d_ee_each = [d for d, _ in ee_clearances]
        d_ee = min(d_ee_each)
        i_rec = rec.n
        rec.n += 1
        rec.t[i_rec] = sim.time_s
        rec.x[i_rec] = x
        rec.d_ee[i_rec] = d_ee
        if is_arm:
            q = sim.joint_positions_rad()
            rec.q[i_rec] = q
            rec.qd[i_rec] = sim.joint_velocities_rad_s()
            proximities = sim.arm_proximities(proximity_radius)
            closest = min(proximities, key=lambda p: p.distance_m)
            rec.d_arm[i_rec] = closest.distance_m
            rec.closest_link[i_rec] = closest.link_index
            row = rec.d_arm_obstacles[i_rec]
            for p in proximities:
                row[p.obstacle_index] = np.fmin(row[p.obstacle_index], p.distance_m)   # NaN-aware
            touching = any(p.distance_m <= contact_m[p.obstacle_index] for p in proximities)
        else:
            touching = any(d <= c for d, c in zip(d_ee_each, contact_m))
        if i > 0:
            rec.mode[i_rec] = rec.mode[i_rec - 1]
            rec.tangent[i_rec] = rec.tangent[i_rec - 1]
        # -- stops ----------------------------------------------------------------------------
        if float(np.linalg.norm(x - goal)) <= GOAL_TOLERANCE_M:
            status = "reached"
            break
        if touching:
            status = "collision"
            break
        if x_prev is not None:
            slow_time = slow_time + dt if np.linalg.norm(x - x_prev) < DEADLOCK_SPEED_M_S * dt else 0.0
            if slow_time > config.deadlock_time:
                status = "deadlock"
                break
        if i == max_steps - 1:
            break
        x_prev = x
        # -- sense, plan, act -----------------------------------------------------------------
        if sensor is not None:
            x_sensed, sensed = sensor.sense(x, obstacles)
        else:
            x_sensed, sensed = x, obstacles
        out = planner.plan(x_sensed, sensed)
        if sensor is not None:
            sensor.predict(out.v_des_world)
        rec.mode[i_rec] = int(out.mode)
        rec.v_des[i_rec] = out.v_des_world
        if out.tangent_world is not None:
            rec.tangent[i_rec] = out.tangent_world
        else:
            rec.tangent[i_rec] = 0.0
        if is_arm:
            inp = ControlInput(q, sim.ee_jacobian_world(), out.v_des_world, dt)
            if wants_proximity:
                inp.proximities = proximities
                inp.point_jacobians = sim.point_jacobians_at_world
                inp.obstacle_velocities = [o.velocity_world for o in obstacles]
                inp.ee_clearances = ee_clearances
                inp.d_min = scenario.d_min
            control = controller.compute(inp)
            cmd = control.qd_rad_s
            if control.safe_stop:
                rec.safe_stop[i_rec] = True
                safe_stop_reason = safe_stop_reason or control.reason
        else:
            cmd = out.v_des_world
        if on_step is not None:
            on_step(sim.time_s, x, out)
        if drawer is not None:
            drawer.update(sim.time_s, x, out)
            drawer.pace(sim.time_s, wall_start)
        sim.step(cmd)
    return status, rec.finish(), safe_stop_reason
