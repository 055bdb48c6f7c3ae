"""The trial runner: scenario -> planner -> controller -> simulation -> record, until a stop.

Stops on `reached` (|x - x_target| <= 5 mm), `timeout` (30 s simulated), `deadlock` (EE
slower than 1 mm/s for more than 2 s away from the goal), `collision` (any robot link
touches an obstacle's simulated body -- a point obstacle stands in as a 2 mm ball -- and the
same test for the point robot) or `stopped_safe` (the controller held the arm still because a
moving obstacle closed in faster than the arm could get away: core.config.STATUSES). What else
watches the trial (the GUI's live drawing, a progress display) is a `TrialObserver` passed in:
this module imports no viz.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, is_dataclass
from typing import Any, Protocol

import numpy as np

from .actuation import VelocityActuator, make_actuator
from .avoider import StopRules, arm_command, plan_step
from .control import ControlInput, Controller, ControlOutput, make_controller
from .control.base import PairRow, ProximityArrays
from .control.diff_drive import DiffDriveController
from .control.qp import SELF_CLEARANCE_AUTO
from .control.swept import corridor_rows, has_moving_ball
from .core import husky, iiwa
from .core.config import (
    AUTO_MAX_TIME_S,
    DEADLOCK_TIME_S,
    GOAL_TOLERANCE_M,
    STATUSES,
    SUPERVISED_PLANNERS,
    TrialConfig,
    time_limit_s,
)
from .core.errors import InputError
from .core.floatvec import FloatVec
from .core.metrics import effort_metrics, straight_line_ratio, trial_metrics
from .core.obstacles import Obstacle
from .core.orientation import orientation_error_deg, rotation_error_world
from .core.records import Trajectory, TrajectoryRecorder
from .core.robot_spec import RobotSpec
from .core.scenario import Scenario
from .core.sensing import NoisySensor
from .core.summary_line import summary_line
from .core.validate import printable
from .core.version import __version__
from .planners import MODE_NAMES, Mode, Planner, PlannerOutput, make_planner, planner_class
from .robots import ArmSimulation, Simulation
from .robots.pose_ik import PoseGoalSearch
from .robots.self_collision import min_self_clearance_m
from .robots.wheeled import WheeledSimulation
from .supervisors import (
    UNSUPERVISED_METRICS,
    ArmAwareSupervisor,
    PoseFinish,
    make_pose_finish,
    make_supervisor,
    pose_finish_available,
    supervision_clearances,
)
from .trial_setup import check_before_building, effective_controller_params, make_sim, trial_arm

__all__ = ["STATUSES", "StepObserver", "TrialConfig", "TrialObserver", "TrialResult", "run_trial",
           "run_trial_config"]

StepObserver = Callable[[float, np.ndarray, PlannerOutput], None]
"""(simulated time [s], EE position (3,) [m], the planner's output) -> None, every step."""


class TrialObserver(Protocol):
    """Watches a trial: `on_start` once the simulation exists, `on_step` every control step."""

    def on_start(self, sim: Simulation, scenario: Scenario) -> None: ...

    def on_step(self, time_s: float, x_world: np.ndarray, out: PlannerOutput) -> None: ...


@dataclass
class TrialResult:
    """A finished trial: its status, metrics, record, and what produced them."""

    status: str
    metrics: dict[str, Any]
    trajectory: Trajectory
    scenario: Scenario
    config: TrialConfig
    seed: int
    q_start: np.ndarray | None = None
    q_target: np.ndarray | None = None
    planner_params_used: dict[str, Any] | None = None
    """Every planner parameter the trial ran with, defaults included (None: the configuration's)."""
    controller_params_used: dict[str, Any] | None = None
    """Every controller parameter the trial ran with, defaults included ({} without an arm)."""

    def to_dict(self) -> dict[str, Any]:
        """The contents of result.json."""
        arm = self.config.sim != "point" and self.scenario.dim == 3
        out: dict[str, Any] = {
            "status": self.status, "planner": self.config.planner,
            "controller": self.config.controller if arm else wheeled_controller_name(self.scenario, self.config),
            "sim": self.config.sim, "scenario": self.scenario.name, "seed": self.seed,
            "noise": self.config.noise,
            "planner_params": dict(self.config.planner_params if self.planner_params_used is None
                                   else self.planner_params_used),
            "controller_params": dict(self.config.controller_params if self.controller_params_used is None
                                      else self.controller_params_used),
        }
        out.update(self.metrics)
        out["modes"] = {str(k): v for k, v in MODE_NAMES.items()}
        out.update({name: None if q is None else q.tolist()
                    for name, q in (("q_start", self.q_start), ("q_target", self.q_target))})
        out.update(version=__version__, config=self.config.to_dict())
        return out

    def summary_line(self) -> str:
        """One line for the terminal (core.summary_line): status, time, path ratio, clearances,
        switches; a supervised trial's fallbacks, planning time and straight ratio."""
        robot = "point" if self.config.sim == "point" else wheeled_controller_name(self.scenario, self.config)
        return summary_line(f"{printable(self.scenario.name)} {self.config.planner} [{self.config.sim}]", self.status,
                            self.metrics, self.scenario.dim, planar_robot=robot, d_min=self.scenario.d_min)


WHEELED_CONTROLLER = "husky, feedback-linearisation"
"""The Husky's controller (control.diff_drive): the reference point's velocity -> (v, w) by
feedback linearisation, scaled into the limits."""


def wheeled_controller_name(scenario: Scenario, config: TrialConfig) -> str | None:
    """The controller of a 2-D robot: the Husky's WHEEL_CONTROLLER, none for the point."""
    return WHEELED_CONTROLLER if scenario.dim == 2 and config.sim != "point" else None


TURN_LIMITED_PLANNERS = ("boundary-following", "boundary-following-smooth", "bug2")
"""Planners that slow down where the boundary turns faster than the Husky can (turn_rate_limit)."""


ORIENTATION_TOLERANCE_DEG = 0.5
"""With a target orientation, a trial is reached when the EE is also within this [deg] of it."""


RUN_TRIAL_ARGS = frozenset({"seed", "gui", "on_step", "observers"})
"""run_trial's own keywords beside TrialConfig's fields."""


def run_trial(scenario: Scenario, planner: str = "boundary-following", sim: str = "dynamic",
              controller: str = "dls", planner_params: dict[str, Any] | None = None,
              controller_params: dict[str, Any] | None = None, noise: float = 0.0,
              max_time: float = AUTO_MAX_TIME_S, deadlock_time: float = DEADLOCK_TIME_S,
              seed: int | None = None, gui: bool = False, on_step: StepObserver | None = None,
              observers: Sequence[TrialObserver] = (), **options: Any) -> TrialResult:
    """Run one trial. `seed` (default: the scenario's, else 0) seeds every random choice;
    `max_time` (0: from the scenario, core.config.time_limit_s) and `deadlock_time` in [s],
    `noise` in [m]; any other TrialConfig option (e.g.
    `sensing_filter` [s]) by keyword (an unknown one is an InputError naming the valid ones).
    Builds the TrialConfig and calls `run_trial_config`."""
    valid = {f.name for f in fields(TrialConfig)}
    for name in options:
        if name not in valid:
            raise InputError(name, f"is not an option of run_trial; use one of {sorted(valid | RUN_TRIAL_ARGS)}")
    config = TrialConfig(planner=planner, controller=controller, sim=sim,
                         planner_params=dict(planner_params or {}),
                         controller_params=dict(controller_params or {}), noise=noise,
                         max_time=max_time, deadlock_time=deadlock_time, **options)
    return run_trial_config(scenario, config, seed=seed, gui=gui, on_step=on_step, observers=observers)


def trial_planner_params(scenario: Scenario, config: TrialConfig) -> dict[str, Any]:
    """The planner's parameters: the config's, and in 2-D the robot's defaults (the Husky's speed
    cap; the unicycle's turn-rate limit; the dynamic Husky's clearance margin for its lag)."""
    planner_params = dict(config.planner_params)
    if scenario.dim == 2:
        planner_params.setdefault("max_speed", husky.PLANNER_SPEED_M_S)   # the Husky's scale, every 2-D sim
        if config.sim != "point" and config.planner in TURN_LIMITED_PLANNERS:
            planner_params.setdefault("turn_rate_limit", husky.MAX_YAW_RATE_RAD_S)   # the unicycle's corners
        if config.sim == "dynamic" and config.planner in TURN_LIMITED_PLANNERS:
            planner_params.setdefault("clearance_margin", husky.TRACKING_MARGIN_M)   # the skid-steer's lag
    return planner_params


def trial_time_limit_s(scenario: Scenario, config: TrialConfig) -> float:
    """The simulated-time limit [s] the trial will run with (core.config.time_limit_s)."""
    params = planner_class(config.planner).make_params(trial_planner_params(scenario, config))
    straight_m = float(np.linalg.norm(scenario.target - scenario.start))
    return time_limit_s(config, scenario.dim, straight_m, params.max_speed)


def run_trial_config(scenario: Scenario, config: TrialConfig, seed: int | None = None,
                     gui: bool = False, on_step: StepObserver | None = None,
                     observers: Sequence[TrialObserver] = ()) -> TrialResult:
    """`run_trial` with a prepared TrialConfig."""
    trial_seed = seed if seed is not None else (scenario.seed if scenario.seed is not None else 0)
    planner_rng, noise_rng, ik_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(trial_seed).spawn(3))
    supervised = config.planner in SUPERVISED_PLANNERS
    arm = trial_arm(scenario, config)
    ctrl = make_controller(config.controller, effective_controller_params(config, supervised), arm)
    check_before_building(scenario, config, supervised)
    planner_params = trial_planner_params(scenario, config)
    planner_class(config.planner).make_params(planner_params)            # bad parameters: before any client
    clearances = supervision_clearances(ctrl, scenario.d_min) if supervised else None
    simulation, q_start, q_target = make_sim(scenario, config, gui, ctrl.start_clearance_m(),
                                              None if clearances is None else (*clearances, ik_rng), arm)
    supervisor = None
    pose_search = None
    pose_finish = None
    q_pose = None
    try:
        if scenario.target_orientation is not None and arm is not None and q_start is not None:
            pose_search = PoseGoalSearch(scenario.obstacles, arm, scenario.target, scenario.target_orientation,
                                         clearances or supervision_clearances(ctrl, scenario.d_min), ik_rng,
                                         ctrl.needs_proximity and ctrl.proximity_model() == "capsules")
            q_pose = pose_search.first([q for q in (q_target, q_start, arm.home_q_rad) if q is not None])
        if q_pose is not None:
            q_target = q_pose                       # the goal configuration: arm-aware's plans end there
        base_world = simulation.base_world if simulation.base_world.shape == scenario.target.shape else None
        plan = make_planner(config.planner, scenario.target, scenario.d_min, planner_params,
                            robot_base_world=base_world)
        plan.reset(planner_rng)
        if clearances is not None and q_target is not None:
            supervisor = make_supervisor(plan, scenario.obstacles, scenario.d_min, *clearances, q_target,
                                         simulation.timestep_s, arm, arm_clearance_rows=config.controller == "qp",
                                         pose_goal=q_pose is not None)
        if q_pose is not None and arm is not None and pose_finish_available():
            pose_finish = make_pose_finish(scenario.obstacles, scenario.d_min,
                                           *(clearances or supervision_clearances(ctrl, scenario.d_min)), q_pose,
                                           scenario.target, simulation.timestep_s, float(plan.params.max_speed),
                                           ik_rng, arm, ctrl.needs_proximity and ctrl.proximity_model() == "capsules",
                                           pose_search.near if pose_search is not None else None,
                                           _self_clearance_m(ctrl, arm))
        watchers: list[TrialObserver] = list(observers)
        if on_step is not None:
            watchers.append(_CallbackObserver(on_step))
        for watcher in watchers:
            watcher.on_start(simulation, scenario)
        sensor = (NoisySensor(config.noise, noise_rng, simulation.timestep_s, config.sensing_filter)
                  if config.noise > 0.0 else None)
        loop = _TrialLoop(simulation, plan, ctrl, scenario, config, sensor, watchers, supervisor)
        loop.pose_finish = pose_finish
        loop.actuator = make_actuator(config, simulation, q_start)
        status, traj = loop.run()
        if loop.arm is not None:
            if loop.orientation_target is not None:
                loop.final_orientation_error_deg = orientation_error_deg(loop.arm.ee_orientation_world(),
                                                                         loop.orientation_target)
            loop.self_clearance_m = min_self_clearance_m(loop.arm, traj.q)
    finally:
        try:
            simulation.close()
        finally:
            if supervisor is not None:
                supervisor.close()
            if pose_search is not None:
                pose_search.close()
            if pose_finish is not None:
                pose_finish.close()
    metrics = _trial_metrics(loop, traj, supervisor)
    if scenario.target_orientation is not None:
        metrics["pose_goal_found"] = q_pose is not None        # a clear configuration at the pose exists
        metrics["pose_finish_plans"] = 0 if pose_finish is None else pose_finish.counters.plans
    return TrialResult(status=status, metrics=metrics, trajectory=traj, scenario=scenario,
                       config=config, seed=trial_seed, q_start=q_start, q_target=q_target,
                       planner_params_used=asdict(plan.params),
                       controller_params_used=_params_of(ctrl) if loop.is_arm else {})


def _self_clearance_m(controller: Controller, arm: RobotSpec) -> float | None:
    """The self clearance [m] the controller's self rows keep (the QP's `self_clearance`, or the
    arm's own), None without self rows."""
    if controller.self_radius_m() <= 0.0:
        return None
    given = float(getattr(getattr(controller, "params", None), "self_clearance", SELF_CLEARANCE_AUTO))
    return arm.self_clearance_m if given == SELF_CLEARANCE_AUTO else given


def _params_of(controller: Controller) -> dict[str, Any]:
    """Every parameter of the controller (its params dataclass), defaults included."""
    params = getattr(controller, "params", None)
    return asdict(params) if is_dataclass(params) and not isinstance(params, type) else {}


def _trial_metrics(loop: _TrialLoop, traj: Trajectory, supervisor: ArmAwareSupervisor | None) -> dict[str, Any]:
    """Every metric of result.json for the finished loop's record."""
    scenario, config, ctrl = loop.scenario, loop.config, loop.controller
    arm = loop.sim.spec if loop.sim.num_joints > 0 else None
    metrics = trial_metrics(traj, scenario, GOAL_TOLERANCE_M, loop.planner.params.max_speed, arm)
    metrics.update(_controller_metrics(loop, traj))
    metrics.update(effort_metrics(traj, arm.joint_torque_limit_n_m if arm is not None else iiwa.JOINT_TORQUE_LIMIT_NM))
    metrics["saturated_steps"] = loop.actuator.saturated_steps
    metrics["min_self_clearance"] = loop.self_clearance_m
    if scenario.target_orientation is not None:
        metrics["final_orientation_error_deg"] = loop.final_orientation_error_deg
    metrics["time_limit"] = loop.time_limit_s
    metrics.update(_body_metrics(loop.sim, traj, metrics))
    metrics["straight_ratio"] = straight_line_ratio(metrics["path_length"], scenario)
    metrics["ee_link_clearance"] = ctrl.ee_link_clearance_m(scenario.d_min) if config.sim != "point" else None
    metrics.update(supervisor.metrics() if supervisor is not None else UNSUPERVISED_METRICS)
    return metrics


@dataclass
class _CallbackObserver:
    """A plain per-step callback as an observer."""

    callback: StepObserver

    def on_start(self, sim: Simulation, scenario: Scenario) -> None:
        pass

    def on_step(self, time_s: float, x_world: np.ndarray, out: PlannerOutput) -> None:
        self.callback(time_s, x_world, out)


def _body_metrics(sim: Simulation, traj: Trajectory, metrics: dict[str, Any]) -> dict[str, Any]:
    """`robot` and `min_clearance_body` [m]: the whole body's closest approach (iiwa: the arm's;
    husky: its collision body; point: the point)."""
    if isinstance(sim, WheeledSimulation):
        body = float(np.min(traj.d_body))
    elif sim.num_joints > 0:
        body = metrics["min_clearance_arm"]
    else:
        body = metrics["min_clearance_ee"]
    robot: dict[str, Any] = (sim.spec.record() if sim.num_joints > 0 and sim.spec is not None
                             else {"name": sim.robot, "urdf": None, "ee_link": None, "dof": 0})
    return {"robot": robot, "min_clearance_body": body}


def _controller_metrics(loop: _TrialLoop, traj: Trajectory) -> dict[str, Any]:
    """What the controller had to do: safe stops (and the first one's reason), QP solve time;
    the link geometry of its clearance rows and who computed the capsules' distances."""
    ctrl, times = loop.controller, loop.controller.solve_times_s
    return {"safe_stops": int(np.count_nonzero(traj.safe_stop)), "evasions": ctrl.counters.evasions,
            "safe_stop_reason": loop.safe_stop_reason or None,
            "qp_solve_us_median": float(np.median(times) * 1e6) if times else None,
            "link_model": ctrl.proximity_model() if ctrl.needs_proximity else None,
            "capsule_backend": loop.arm.capsule_backend_used if loop.arm is not None else None}


class _TrialLoop:
    """One trial's control loop: measure, check the stops, sense, plan, act, step."""

    def __init__(self, sim: Simulation, planner: Planner, controller: Controller, scenario: Scenario,
                 config: TrialConfig, sensor: NoisySensor | None, observers: Sequence[TrialObserver],
                 supervisor: ArmAwareSupervisor | None = None) -> None:
        self.sim, self.planner, self.controller = sim, planner, controller
        self.supervisor = supervisor
        """Supervised runs (arm-aware, rrt-connect): it may drive the arm, and its window rule
        replaces the per-step deadlock rule."""
        self.scenario, self.config, self.sensor, self.observers = scenario, config, sensor, observers
        self.dt = sim.timestep_s
        straight_m = float(np.linalg.norm(scenario.target - scenario.start))
        self.time_limit_s = time_limit_s(config, scenario.dim, straight_m, planner.params.max_speed)
        self.max_steps = int(math.ceil(self.time_limit_s / self.dt)) + 1
        self.wheeled = sim if isinstance(sim, WheeledSimulation) else None
        self.drive = (DiffDriveController(sim.ahead_m, husky.MAX_SPEED_M_S, husky.MAX_YAW_RATE_RAD_S)
                      if isinstance(sim, WheeledSimulation) else None)
        """The wheeled robot's controller: the planner's velocity -> (forward speed, yaw rate)."""
        self.rec = TrajectoryRecorder(self.max_steps, sim.num_joints, len(sim.obstacles),
                                      dim=scenario.dim, wheeled=self.wheeled is not None)
        self.proximity_radius_m = controller.proximity_radius_m()
        self.self_radius_m = controller.self_radius_m()
        self.final_orientation_error_deg: float | None = None
        self.self_clearance_m: float | None = None
        """The smallest distance between non-adjacent links [m] (robots.self_collision; None: no arm)."""
        self.is_arm = sim.num_joints > 0
        self.arm = sim if isinstance(sim, ArmSimulation) else None
        """The PyBullet arm's array fast paths (None: another simulation, through the protocol)."""
        self.orientation_target = scenario.target_orientation if self.arm is not None else None
        """The EE's target orientation [x, y, z, w] (None: free)."""
        self.capsules = (self.arm is not None and controller.needs_proximity
                         and controller.proximity_model() == "capsules")
        """The controller's proximities come from the capsule model; the record's from the mesh."""
        if self.capsules and self.arm is not None:
            self.arm.capsule_backend = controller.capsule_backend()
        self.stop_rules = StopRules(scenario.target.tolist(), self.dt, config.deadlock_time)
        """The stopping rules (the Avoider's: avoider.rules)."""
        self.safe_stop_reason = ""
        self.outrun = False
        """The controller held the arm still for an outrun (ends the trial as stopped_safe)."""
        self.pose_finish: PoseFinish | None = None
        """A pose target's finish (supervisors.pose_finish): a joint plan to the clear pose goal
        configuration when the reactive layer cannot turn the EE at the target (None: none)."""
        self.actuator = VelocityActuator(sim)
        """Turns the controller's joint velocities into the simulation's command (actuation)."""
        self.swept_horizon_s = controller.swept_horizon_s() if controller.needs_proximity else 0.0
        self.moving_balls = has_moving_ball(sim.obstacles)
        """Some obstacle has a corridor the controller's swept rows keep out of (control.swept)."""

    def run(self) -> tuple[str, Trajectory]:
        """Step until a stop; the status and the record."""
        status = "timeout"
        for i in range(self.max_steps):
            x, x_floats, ee_clearances, proximities, touching = self._measure()
            finishing = self.pose_finish if self.pose_finish is not None and self.pose_finish.tracker else None
            stop = self.stop_rules.check(x_floats, self.planner, self.outrun, touching, self._orientation_reached,
                                         self.supervisor or finishing)    # a tracked finish: no deadlock rule
            if stop is not None or i == self.max_steps - 1:
                status = stop or status
                self._carry_mode(self.rec.n - 1)
                self._notify_last(x)
                break
            self._act(x, ee_clearances, proximities)
        return status, self.rec.finish()

    def _notify_last(self, x: np.ndarray) -> None:
        """The observers see the last recorded step too (no command: the trial ends there), so
        they are called once per recorded step."""
        out = PlannerOutput(np.zeros_like(x), Mode(int(self.rec.mode[self.rec.n - 1])))
        for observer in self.observers:
            observer.on_step(self.sim.time_s, x, out)

    def _carry_mode(self, i_rec: int) -> None:
        """Row i_rec's mode and tangent as the row before's (a row no plan wrote: the last one,
        or one the supervisor drove)."""
        if i_rec > 0:
            self.rec.mode[i_rec] = self.rec.mode[i_rec - 1]
            self.rec.tangent[i_rec] = self.rec.tangent[i_rec - 1]

    def _measure(self) -> tuple[np.ndarray, list[float], list[tuple[float, FloatVec]], ProximityArrays | None,
                                bool]:
        """Record this step's state and clearances: x (array and floats), each obstacle's
        distance and normal at x, the controller's link pairs (if it reads the mesh's), and
        whether any part of the robot touches."""
        sim, rec = self.sim, self.rec
        x = sim.ee_position_world()
        x_floats = x.tolist()
        ee_clearances = [o.distance_and_normal_floats(x_floats) for o in sim.obstacles]
        d_ee_each = [d for d, _ in ee_clearances]
        i_rec = rec.n
        rec.n += 1
        rec.t[i_rec] = sim.time_s
        rec.x[i_rec] = x
        rec.d_ee[i_rec] = min(d_ee_each)
        batch: ProximityArrays | None = None
        if self.is_arm:
            rec.q[i_rec] = sim.joint_positions_rad()
            rec.qd[i_rec] = sim.joint_velocities_rad_s()
            rec.tau_gravity[i_rec] = self.actuator.gravity_torque_n_m(rec.q[i_rec])
            if self.actuator.tracks_reference:
                rec.x_ref[i_rec] = self.actuator.reference_ee_world()
            batch, touching = self._record_arm_clearances(i_rec)
        elif self.wheeled is not None:
            rec.pose[i_rec] = self.wheeled.base_pose()
            rec.d_body[i_rec] = self.wheeled.body_clearance_m()
            touching = bool(rec.d_body[i_rec] <= 0.0)
        else:
            touching = any(d <= c for d, c in zip(d_ee_each, sim.contact_distances_m))
        return x, x_floats, ee_clearances, batch, touching

    def _record_arm_clearances(self, i_rec: int) -> tuple[ProximityArrays | None, bool]:
        """Record row i_rec's arm clearances; the mesh pairs' arrays if the controller reads them; a touch."""
        contact = self.sim.contact_distances_m
        if self.arm is not None and (self.capsules or not self.controller.needs_proximity):
            return None, self.rec.record_arm_pairs(i_rec, self.arm.arm_clearance_pairs(), contact)
        batch = self._proximities()
        batch_pairs = zip(batch[0].tolist(), batch[1].tolist(), batch[2].tolist())
        return batch, self.rec.record_arm_pairs(i_rec, batch_pairs, contact)

    def _proximities(self) -> ProximityArrays:
        """This step's link-obstacle pairs within the controller's radius, as arrays."""
        radius = 0.0 if self.capsules else self.proximity_radius_m   # 0: each obstacle's nearest
        if self.arm is not None:
            return self.arm.arm_proximity_arrays(radius)
        pairs = self.sim.arm_proximities(radius)
        found = ControlInput(np.zeros(0), np.zeros((3, 0)), np.zeros(3), self.dt, pairs).proximity_arrays()
        if found is None:
            raise RuntimeError("the simulation reported no link-obstacle pair")
        return found

    def _orientation_reached(self) -> bool:
        """No target orientation, or the EE within ORIENTATION_TOLERANCE_DEG of it."""
        if self.orientation_target is None or self.arm is None:
            return True
        return orientation_error_deg(self.arm.ee_orientation_world(), self.orientation_target) \
            <= ORIENTATION_TOLERANCE_DEG

    def _sense_and_plan(self, x: np.ndarray, ee_clearances: list[tuple[float, FloatVec]]) -> PlannerOutput:
        """The Avoider's plan step (avoider.plan_step) on the simulation's obstacles, the EE
        clearances the record computed once, this trial's sensor and supervisor."""
        return plan_step(self.planner, x, self.sim.obstacles, ee_clearances, self.sensor,
                         self.supervisor.observe if self.supervisor is not None else None)

    def _act(self, x: np.ndarray, ee_clearances: list[tuple[float, FloatVec]],
             proximities: ProximityArrays | None) -> None:
        """Plan at x, turn the plan into a command, tell the observers, step the simulation."""
        sim, rec = self.sim, self.rec
        i_rec = rec.n - 1
        finishing = self.pose_finish is not None and self.pose_finish.tracker is not None
        if finishing and self._finish(x, i_rec, ee_clearances, proximities):     # its plan first
            if self.supervisor is not None:
                self.supervisor.skip()
            return
        if self.supervisor is not None and self._supervise(x, i_rec, ee_clearances, proximities):
            if self.pose_finish is not None:
                self.pose_finish.skip()
            return
        if not finishing and self.pose_finish is not None and self._finish(x, i_rec, ee_clearances, proximities):
            return
        out = self._sense_and_plan(x, ee_clearances)
        rec.mode[i_rec] = int(out.mode)
        rec.v_des[i_rec] = out.v_des_world
        rec.tangent[i_rec] = out.tangent if out.tangent is not None else 0.0
        cmd = out.v_des_world
        if self.is_arm:
            cmd = self._control(x, i_rec, out.v_des_world, ee_clearances, proximities)
        if self.drive is not None:
            cmd = rec.u[i_rec] = self.drive.command(rec.pose[i_rec], out.v_des_world)
        for observer in self.observers:
            observer.on_step(sim.time_s, x, out)
        self._send(cmd, i_rec)

    def _world_now(self, x: np.ndarray) -> list[Obstacle]:
        """The obstacles as the robot knows them this step: the simulation's (true), or the
        sensor's estimates after this step's measurement."""
        if self.sensor is None:
            return self.sim.obstacles
        return self.sensor.sense(x, self.sim.obstacles)[1]

    def _obstacle_velocities(self) -> list[np.ndarray]:
        """Each obstacle's velocity [m/s] for the clearance rows: the sensor's estimate from the
        noisy positions when sensing is noisy, else the scenario's (true) velocity now."""
        if self.sensor is not None:
            return self.sensor.obstacle_velocities()
        return [o.velocity_world for o in self.sim.obstacles]

    def _control(self, x: np.ndarray, i_rec: int, v_des_world: np.ndarray,
                 ee_clearances: list[tuple[float, FloatVec]], proximities: ProximityArrays | None,
                 qd_ref_rad_s: np.ndarray | None = None) -> np.ndarray:
        """The controller's joint velocities [rad/s] for this step's v_des [m/s] (and a
        supervisor's joint reference [rad/s], if any); a safe stop (and an outrun) is recorded."""
        control = self._arm_command(x, v_des_world, ee_clearances, proximities, i_rec, qd_ref_rad_s)
        if control.safe_stop:
            self.rec.safe_stop[i_rec] = True
            self.safe_stop_reason = self.safe_stop_reason or control.reason
            self.outrun = self.outrun or control.outrun
        return control.qd_rad_s

    def _arm_command(self, x: np.ndarray, v_des_world: np.ndarray, ee_clearances: list[tuple[float, FloatVec]],
                     proximities: ProximityArrays | None, i_rec: int,
                     qd_ref_rad_s: np.ndarray | None = None) -> ControlOutput:
        """The controller's command from PyBullet's measurements, through the Avoider's one
        input path (avoider.arm_command): the capsule pairs or the mesh arrays, the EE's angular
        Jacobian from the PyBullet arm."""
        sim, arm, needs = self.sim, self.arm, self.controller.needs_proximity
        rows = arm.capsule_proximity_rows(self.proximity_radius_m) if needs and self.capsules and arm else None
        angular = arm.ee_angular_jacobian_world() if needs and arm is not None else None
        turn = (rotation_error_world(arm.ee_orientation_world(), self.orientation_target)
                if needs and arm is not None and self.orientation_target is not None else None)
        near = (arm.self_rows_for_qp(self.self_radius_m)
                if needs and arm is not None and self.self_radius_m > 0.0 else None)
        return arm_command(self.controller, self.rec.q[i_rec].copy(), sim.ee_jacobian_world(), v_des_world, self.dt,
                           self._obstacle_velocities, ee_clearances, self.scenario.d_min, sim.point_jacobians_at_world,
                           angular, x, rows, proximities, qd_ref_rad_s=qd_ref_rad_s, orientation_error_world=turn,
                           self_rows=near, swept=self._swept_rows() if needs else None)

    def _swept_rows(self) -> tuple[list[PairRow], list[np.ndarray]] | None:
        """The links' capsules against each moving ball's corridor over the controller's swept
        horizon (control.swept): its prescribed motion ahead (the scenario's), or with noisy sensing
        its estimated velocity held from where it is now."""
        arm = self.arm
        if arm is None or not self.moving_balls:
            return None
        estimates = self.sensor.obstacle_velocities() if self.sensor is not None else None
        return corridor_rows(arm.link_capsules_world, self.sim.obstacles, estimates, self.swept_horizon_s,
                             self.proximity_radius_m)

    def _send(self, cmd: np.ndarray, i_rec: int) -> None:
        """Step the simulation with this step's command (an arm's through its actuator: joint
        velocities, or the computed torques that track them) and record the applied torque."""
        rec = self.rec
        if self.is_arm:
            cmd = self.actuator.command(cmd, rec.q[i_rec], rec.qd[i_rec])
        self.sim.step(cmd)
        if self.is_arm:
            self.actuator.after_step()
            rec.tau[i_rec] = self.actuator.applied_torque_n_m()

    def _supervise(self, x: np.ndarray, i_rec: int, ee_clearances: list[tuple[float, FloatVec]],
                   proximities: ProximityArrays | None) -> bool:
        """Let the supervisor drive this step (True: it did, the arm has been stepped): its
        joint reference goes through the controller when that tracks joint references (the
        QP: every clearance row still binds), else it is the command; EE speed capped."""
        if self.supervisor is None:
            return False
        if self.supervisor.tracker is not None:       # it drives: it needs the world as sensed now
            self.supervisor.observe(self._world_now(x))
        qd = self.supervisor.override(x, self.rec.q[i_rec])
        if qd is None and self.supervisor.status is None:
            return False
        self._drive(x, i_rec, qd, self.supervisor, ee_clearances, proximities)
        return True

    def _finish(self, x: np.ndarray, i_rec: int, ee_clearances: list[tuple[float, FloatVec]],
                proximities: ProximityArrays | None) -> bool:
        """Let the pose finish drive this step (True: it did, the arm has been stepped)."""
        finish, arm = self.pose_finish, self.arm
        if finish is None or arm is None or self.orientation_target is None:
            return False
        if finish.tracker is not None or self.sensor is None:    # it may drive: the world as sensed now
            finish.observe(self._world_now(x))
        error_deg = orientation_error_deg(arm.ee_orientation_world(), self.orientation_target)
        qd = finish.update(x, self.rec.q[i_rec], error_deg)
        if qd is None:
            return False
        self._drive(x, i_rec, qd, finish, ee_clearances, proximities)
        return True

    def _drive(self, x: np.ndarray, i_rec: int, qd: np.ndarray | None, driver: ArmAwareSupervisor | PoseFinish,
               ee_clearances: list[tuple[float, FloatVec]], proximities: ProximityArrays | None) -> None:
        """Step the arm with a supervisor's joint reference qd [rad/s] (None: hold still): through
        the controller when it tracks joint references (the QP: every clearance row still binds),
        else as the command; the EE speed capped by the driver."""
        self._carry_mode(i_rec)
        jac = self.sim.ee_jacobian_world()
        if qd is None:
            qd = np.zeros(self.sim.num_joints)            # the trial ends at the next check
        elif self.controller.tracks_joint_reference:
            qd = self._control(x, i_rec, jac @ qd, ee_clearances, proximities, qd_ref_rad_s=qd)
        qd = driver.limit_command(qd, jac)
        v_world = jac @ qd
        self.rec.v_des[i_rec] = v_world
        out = PlannerOutput(v_world, Mode(int(self.rec.mode[i_rec])))
        for observer in self.observers:
            observer.on_step(self.sim.time_s, x, out)
        self._send(qd, i_rec)
