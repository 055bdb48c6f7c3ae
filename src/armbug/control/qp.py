"""Whole-arm QP velocity controller (NEO / Faverjon-Tournassoud style), one daqp solve per step.

Each step, over z = [qd (n), sigma (1)]:

    min  1/2 |J qd - v_des|^2 + 1/2 lambda |qd|^2 + 1/2 w sigma^2   (+ 1/2 w_ref |qd - qd_ref|^2
                                                                      with a joint reference)
    s.t. n_k^T J_k qd + sigma >= -xi (d_k - d_s) / (d_i - d_s) + n_k^T v_obs,k   for every
                                        link-obstacle pair k closer than d_i = d_s + margin
                                        (d_s = arm_clearance; for the EE link, whose EE point the
                                        planner keeps d_min away, min(arm_clearance, d_min - its
                                        reach from the EE point): `ee_link_clearance_rule`), and the
                                        same for the EE point itself with d_s = d_min - 3 mm
         lower <= qd <= upper           joint speed limits and position-limit dampers
         0 <= sigma <= sigma_max

d_k is the link's distance to the obstacle's surface, n_k the unit normal from the obstacle
to the link's closest point and J_k the linear Jacobian at that point, so n_k^T J_k qd is the
rate of change of d_k (velocity damper: the arm may approach at most at xi (d - d_s)/(d_i - d_s)
and never closer than d_s). The slack sigma keeps small violations (sensing noise, a link
already inside d_s) solvable; beyond sigma_max the QP is infeasible and the controller
commands a safe stop (qd = 0) and says why, it never raises.

With moving balls in the scene the step is solved again with the swept rows (control.swept: the
same dampers against each ball's corridor over the next `swept_horizon`), under a slack of their
own, the rows above held to the slack the first solve needed (`_solve_swept`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..core.float_buffer import FloatBuffer
from ..core.iiwa import IIWA14, RobotSpec
from ..core.proximity import CAPSULE_BACKENDS
from .base import ControlInput, Controller, ControlOutput
from .constraints import (
    Constraint,
    EeClearance,
    JointBox,
    JointPositionLimit,
    JointSpeedLimit,
    LinkClearance,
    RowBuffer,
    SelfClearance,
)
from .evasion import EvadingQp
from .solvers import QpWorkspace, make_qp_solver
from .swept import SWEPT_HORIZON_S

ARM_CLEARANCE_M = 0.1
"""d_s: the distance every link keeps from every obstacle surface [m] (`--arm-clearance`)."""
EE_LINK_CLEARANCE_AUTO = -1.0
"""`ee_link_clearance` default: d_s for the end-effector link itself follows the rule
`ee_link_clearance_rule` (min(arm_clearance, d_min - the link's reach from the EE point), at
least EE_BODY_MIN_CLEARANCE_M, or arm_clearance or d_min if smaller):
the planner keeps the EE point d_min away, and a larger d_s would fight it. A value >= 0
given as a parameter overrides the rule."""
EE_BODY_MIN_CLEARANCE_M = 0.02
"""The rule's floor [m]: the end-effector body keeps at least this (or arm_clearance when that is
smaller) however large it is against d_min. A hand wider than d_min (the Panda's is 0.21 m across,
reach 0.116 m from the flange; clutter's d_min 0.095 m) would otherwise get d_s = 0 and graze the
obstacles (Panda clutter: fingers 0.3 mm from a box); with 2 cm it turns the wrist instead. The
iiwa's EE link (reach 0.056 m) keeps d_min - reach >= 0.044 m in every 3-D suite: unchanged."""
INFLUENCE_MARGIN_M = 0.2
"""d_i = d_s + this [m]: pairs farther than d_i are not constrained."""
APPROACH_GAIN_M_S = 0.5
"""xi: the largest approach speed allowed at d_i [m/s]."""
REGULARISATION = 1e-3
"""lambda: joint-velocity regularisation, [m^2] per (rad)^2 ... small: the task leads."""
SLACK_WEIGHT = 1e4
"""w: the cost of using the clearance slack."""
SLACK_MAX_M_S = 0.05
"""sigma_max [m/s]: a larger violation than this makes the step infeasible (safe stop)."""
EE_INFLUENCE_M = 0.05
"""The EE point's own damper acts within d_min + this [m] ..."""
EE_HARD_MARGIN_M = 0.003
"""... and never lets it closer than d_min - this [m]: the planner holds d_min, the QP makes
sure that trading tracking for arm clearance cannot push the end effector inside."""
START_CLEARANCE_MARGIN_M = 0.01
"""The start configuration keeps arm_clearance + this [m] where the IK's null space allows."""
OUTRUN_REASON = "outrun: a moving obstacle closes in on a link faster than the joint speed limits let it get away"
"""The safe stop's reason when it is an outrun (`outrun_rows`)."""
EVADE_SLACK_MAX_M_S = 1.0
"""The moving obstacles' rows' sigma_max [m/s] in an evading step (a moving obstacle made the step
infeasible, no outrun; control.evasion): the static rows keep SLACK_MAX_M_S."""
EVADE_REASON = ("evade: a moving obstacle made the clearance rows infeasible; the least violation of its "
                "rows instead (static rows kept)")
PINCH_REASON = ("outrun (pinch): a moving obstacle closes in on a link that the static obstacles and the joint "
                "speed limits leave no way out fast enough")
"""The protective stop's reason when the evading step shows a pinch (`QpController._pinched`)."""
PINCH_NEAR_M = 0.005
"""A pinch stops the arm only once the pressed pair is within this much [m] beyond its d_s: farther
out the evading step goes on (the obstacle may turn or pass; the bar is d_s - 1 cm)."""
OUTRUN_NEAR_M = 0.03
"""An outrun ends the trial (`stopped_safe`) only within this much [m] beyond the pair's d_s:
farther out an obstacle that closes in fast is still likely to pass by (it moves on; the
damper's closing speed is its velocity now), and an infeasible step is an ordinary safe stop."""
JOINT_REFERENCE_WEIGHT = 1.0
"""With a joint-velocity reference (a tracked plan), the cost adds this weight [m^2/rad^2]
times |qd - qd_ref|^2: the whole arm follows the plan, not only the EE, and the clearance
rows still bind."""
SOLVER = "daqp"
"""daqp is called directly (~5 us at this size); any other qpsolvers dense solver goes through
qpsolvers.solve_qp (the fallback, ~15 us more)."""


SELF_COLLISION_DEFAULT = True
"""The self-clearance rows are on (`self_collision=false` turns them off), for the pairs that can meet
inside the joint limits (`RobotSpec.self_row_pairs`, robots.self_pairs) and whose capsules keep
their clearance at the home posture. With every non-adjacent pair the capsules held some tracked
joint-space plans where the meshes never come near (the iiwa's links 2 and 4: capsules 1 cm,
meshes >= 8.2 cm anywhere inside the limits; rrt-connect on clutter seed 1 timed out); pruned, it
reaches. result.json's min_self_clearance is measured either way."""
SELF_CLEARANCE_AUTO = -1.0
"""`self_clearance` default: the arm's own (its data file's `self_clearance_m`, 1 cm)."""
SELF_INFLUENCE_M = 0.02
"""A non-adjacent link pair's damper acts within its d_s + this [m] (it was 3 cm: 2 cm asks fewer
pairs on the meshes each step; benchmarks/self_rows_cost.py)."""

ORIENTATION_WEIGHT = 0.01
"""w_o: the orientation task's weight in the cost, 1/2 w_o |A qd - k e|^2 [per (rad/s)^2], against the
position task's 1 [per (m/s)^2]: a secondary task. It never wins over clearance, whose rows are
constraints (and their slack costs SLACK_WEIGHT)."""
ORIENTATION_GAIN_1_S = 3.0
"""k: the commanded EE angular velocity per rad of orientation error [1/s]."""
ORIENTATION_MAX_RAD_S = 0.5
"""|k e| is capped at this [rad/s]."""

SWEPT_SLACK_MAX_M_S = 1.0
"""The swept rows' own slack's bound [m/s] (control.swept): a link inside a ball's corridor gets out
as fast as the true-position rows and the joint box allow, the rest of the damper is given up."""
SWEPT_STATIC_SLACK_TOLERANCE_M_S = 1e-4
"""The step with swept rows keeps the true-position rows' slack within the ordinary step's plus this [m/s]
(a solver's tolerance)."""
SWEPT_SLACK_WEIGHT = 1e3
"""The swept rows' slack's weight (the true-position rows' is SLACK_WEIGHT): the corridor ahead
of a ball yields to the task before the rows of where every obstacle is now do."""

INITIAL_STACK_ROWS = 32
"""Point rows preallocated in the cost-and-rows stack; it doubles when a step needs more."""


LINK_MODELS = ("capsules", "mesh")
LINK_MODEL = "capsules"
"""Link geometry of the clearance rows: the conservative capsules (default: their distance is
never more than the mesh's, and the query costs a fraction) or PyBullet's meshes."""


@dataclass(frozen=True)
class QpParams:
    """The QP's distances [m], gains [m/s], weights, solver name, link model and who computes
    the capsules' distances (see the constants; capsule_backend: core.proximity.CAPSULE_BACKENDS)."""

    arm_clearance: float = ARM_CLEARANCE_M
    ee_link_clearance: float = EE_LINK_CLEARANCE_AUTO
    influence_margin: float = INFLUENCE_MARGIN_M
    ee_influence: float = EE_INFLUENCE_M
    ee_hard_margin: float = EE_HARD_MARGIN_M
    approach_gain: float = APPROACH_GAIN_M_S
    regularisation: float = REGULARISATION
    slack_weight: float = SLACK_WEIGHT
    slack_max: float = SLACK_MAX_M_S
    solver: str = SOLVER
    link_model: str = LINK_MODEL
    capsule_backend: str = "auto"
    self_collision: bool = SELF_COLLISION_DEFAULT
    self_clearance: float = SELF_CLEARANCE_AUTO
    self_influence: float = SELF_INFLUENCE_M
    orientation_weight: float = ORIENTATION_WEIGHT
    orientation_gain: float = ORIENTATION_GAIN_1_S
    swept_horizon: float = SWEPT_HORIZON_S
    swept_slack_weight: float = SWEPT_SLACK_WEIGHT

    def __post_init__(self) -> None:
        if not isinstance(self.self_collision, bool):
            raise InputError("qp.self_collision", f"must be true or false, got {self.self_collision!r}")
        sc = self.self_clearance
        if isinstance(sc, bool) or not isinstance(sc, (int, float)) or not math.isfinite(sc) \
                or (sc < 0.0 and sc != SELF_CLEARANCE_AUTO):
            raise InputError("qp.self_clearance", f"must be a finite number >= 0 (or {SELF_CLEARANCE_AUTO}: the "
                                                  f"arm's own), got {sc!r}")
        for name in ("arm_clearance", "influence_margin", "ee_influence",
                     "ee_hard_margin", "approach_gain", "regularisation",
                     "slack_weight", "slack_max", "self_influence", "orientation_weight",
                     "orientation_gain", "swept_horizon", "swept_slack_weight"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0.0:
                raise InputError(f"qp.{name}", f"must be a finite number >= 0, got {value!r}")
        ee = self.ee_link_clearance
        if isinstance(ee, bool) or not isinstance(ee, (int, float)) or not math.isfinite(ee) \
                or (ee < 0.0 and ee != EE_LINK_CLEARANCE_AUTO):
            raise InputError("qp.ee_link_clearance", f"must be a finite number >= 0 (or {EE_LINK_CLEARANCE_AUTO}: "
                                                     f"the rule), got {ee!r}")
        if self.link_model not in LINK_MODELS:
            raise InputError("qp.link_model", f"unknown link model {self.link_model!r}; use one of "
                                              f"{list(LINK_MODELS)}")
        if self.capsule_backend not in CAPSULE_BACKENDS:
            raise InputError("qp.capsule_backend", f"unknown {self.capsule_backend!r}; use one of "
                                                   f"{list(CAPSULE_BACKENDS)}")
        if self.influence_margin <= 0.0:
            raise InputError("qp.influence_margin", "must be > 0")


def ee_link_clearance_rule(arm_clearance_m: float, d_min_m: float, link_model: str = LINK_MODEL,
                           spec: RobotSpec = IIWA14) -> float:
    """d_s of the end-effector link [m]: as much as d_min and the link's own size allow,
    min(arm_clearance, max(d_min - reach, min(EE_BODY_MIN_CLEARANCE_M, d_min))), reach = how far the
    EE body (in `link_model`'s geometry) extends from the EE point (the arm's `RobotSpec`); never
    below 0, and the floor never more than d_min itself."""
    reach = spec.ee_link_reach_capsule_m if link_model == "capsules" else spec.ee_link_reach_mesh_m
    return max(0.0, min(arm_clearance_m, max(d_min_m - reach, min(EE_BODY_MIN_CLEARANCE_M, d_min_m))))


class QpController(Controller):
    """See the module docstring. Composes its `constraints` (joint speed and position limits,
    link and EE clearance) with one solve; limits from `spec` (default the iiwa 14)."""

    name = "qp"
    needs_proximity = True
    tracks_joint_reference = True

    def __init__(self, params: QpParams | None = None, spec: RobotSpec = IIWA14) -> None:
        super().__init__()
        self.params = p = QpParams() if params is None else params
        self.spec = spec
        self._solver = make_qp_solver(p.solver)
        self._link_clearance = LinkClearance(p.arm_clearance, max(p.ee_link_clearance, 0.0), p.influence_margin,
                                             p.approach_gain, spec)
        self._ee_d_min_m: float | None = None
        self.clearance_constraints: list[Constraint] = [
            self._link_clearance,
            EeClearance(p.ee_influence, p.ee_hard_margin, p.approach_gain, spec)]
        self._self_clearance: SelfClearance | None = None
        if p.self_collision and spec.self_row_pairs:
            d_self = spec.self_clearance_m if p.self_clearance == SELF_CLEARANCE_AUTO else float(p.self_clearance)
            self._self_clearance = SelfClearance(d_self, p.self_influence, p.approach_gain, spec.link_joint_count)
            self.clearance_constraints.append(self._self_clearance)
        self._joint_box = JointBox(JointSpeedLimit(spec), JointPositionLimit(spec))
        """The default bound constraints' intersection in one pass (used while `bound_constraints`
        is still exactly them)."""
        self.bound_constraints: list[Constraint] = list(self._joint_box.constraints)
        self._n = n = spec.num_joints
        self._rows = RowBuffer(n, link_joint_count=spec.link_joint_count)
        self._stack = CostAndRowStack(n)
        self._workspace = QpWorkspace(n + 1)
        self._evading = EvadingQp(n, self._solver, p.slack_weight)
        self._swept_rows = RowBuffer(n, link_joint_count=spec.link_joint_count)
        self._swept_qp = EvadingQp(n, self._solver, p.slack_weight, p.swept_slack_weight)
        """The step with swept rows (control.swept): their own slack next to the clearance slack."""
        self._p_mat = np.zeros((n + 1, n + 1))                     # (n + 1, n + 1)
        self._p_mat[n, n] = p.slack_weight
        self._q_vec = np.zeros(n + 1)                              # (n + 1,)
        self._regularisation = p.regularisation * np.eye(n)        # (n, n) lambda I
        self._p_qd, self._q_qd = self._p_mat[:n, :n], self._q_vec[:n]   # views: the qd block

    @property
    def constraints(self) -> list[Constraint]:
        """Every constraint the QP composes, bounds first."""
        return [*self.bound_constraints, *self.clearance_constraints]

    def proximity_model(self) -> str:
        return self.params.link_model

    def capsule_backend(self) -> str:
        return self.params.capsule_backend

    def self_radius_m(self) -> float:
        return self._self_clearance.radius_m() if self._self_clearance is not None else 0.0

    def proximity_radius_m(self) -> float:
        p = self.params
        return max(p.arm_clearance, p.ee_link_clearance) + p.influence_margin

    def ee_link_clearance_m(self, d_min_m: float | None) -> float | None:
        """The d_s the end-effector link keeps [m] at this d_min (the parameter, else the rule)."""
        p = self.params
        if p.ee_link_clearance != EE_LINK_CLEARANCE_AUTO:
            return float(p.ee_link_clearance)
        if d_min_m is None:
            return None
        return ee_link_clearance_rule(p.arm_clearance, d_min_m, p.link_model, self.spec)

    def start_clearance_m(self) -> float | None:
        return self.params.arm_clearance + START_CLEARANCE_MARGIN_M

    def swept_horizon_s(self) -> float:
        return float(self.params.swept_horizon)

    def constraint_rows(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """G (m, n), h (m,) of the clearance constraints written G qd <= h (slack not
        included); views into a buffer reused by the next call."""
        self._rows.clear()
        for constraint in self.clearance_constraints:
            constraint.add_rows(inp, self._rows)
        return self._rows.rows()

    def _fill_bounds(self, inp: ControlInput) -> None:
        """Intersect every constraint's bounds into the workspace's lb[:n], ub[:n] [rad/s]; the
        slack's are 0 and sigma_max."""
        n = self._n
        ws = self._workspace
        if self.bound_constraints == self._joint_box.constraints:      # the box on floats, one write each
            lower, upper = self._joint_box.bound_lists(inp.q_rad, inp.timestep_s)
            lower.append(0.0)
            upper.append(self.params.slack_max)
            ws.write_bounds(lower, upper)
            return
        lb, ub = ws.lb_qd, ws.ub_qd
        lb.fill(-np.inf)
        ub.fill(np.inf)
        for constraint in self.bound_constraints:
            constraint.intersect_bounds(inp, lb, ub)
        ws.lb[n], ws.ub[n] = 0.0, self.params.slack_max

    def _fill_cost_and_rows(self, inp: ControlInput) -> int:
        """P = J^T J + lambda I, q = -J^T v_des and every clearance row (the rows written into
        `_rows`, then the queued point rows) into the workspace; returns the row count."""
        n, rows, ws = self._n, self._rows, self._workspace
        generic, floats, points = rows.count, len(rows.float_rows), len(rows.point_links)
        m = generic + floats + points
        ws.reserve(m)
        product = self._stack.product(inp.ee_jacobian, inp.ee_angular_jacobian, inp.v_des_world,
                                      rows.point_terms, inp.ee_jacobian_6)
        np.add(product[:n], self._regularisation, out=self._p_qd)
        self._q_qd[:] = product[n]
        if inp.qd_ref_rad_s is not None:                 # 1/2 w |qd - qd_ref|^2
            self._p_qd[np.diag_indices(n)] += JOINT_REFERENCE_WEIGHT
            self._q_qd -= JOINT_REFERENCE_WEIGHT * inp.qd_ref_rad_s
        if inp.orientation_error_world is not None and inp.ee_angular_jacobian is not None:
            self._add_orientation_task(inp.ee_angular_jacobian, inp.orientation_error_world)
        views = ws.views(m)
        g, h = views.g, views.h
        if generic:
            g[:generic], h[:generic] = rows.g[:generic], rows.h[:generic]
        if floats:
            g[generic:generic + floats] = rows.float_rows
            ws.write_h(generic, rows.float_h)
        if points:
            np.multiply(product[n + 1:], rows.point_masks(), out=g[generic + floats:])
            ws.write_h(generic + floats, rows.point_h)
        return m

    def _add_orientation_task(self, angular: np.ndarray, error_world: np.ndarray) -> None:
        """1/2 w_o |A qd - omega|^2 into the cost (A the EE's angular Jacobian (3, n), omega = k e
        capped at ORIENTATION_MAX_RAD_S [rad/s])."""
        p = self.params
        omega = p.orientation_gain * np.asarray(error_world, dtype=float)
        speed = float(np.linalg.norm(omega))
        if speed > ORIENTATION_MAX_RAD_S:
            omega *= ORIENTATION_MAX_RAD_S / speed
        self._p_qd += p.orientation_weight * (angular.T @ angular)
        self._q_qd -= p.orientation_weight * (angular.T @ omega)

    def supports_orientation(self) -> bool:
        return True

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Gather every constraint's rows and bounds into the preallocated workspace; one solve.
        qd [rad/s], or a safe stop (qd = 0) with the reason when the QP is infeasible."""
        n = self._n
        if inp.d_min is not None and inp.d_min != self._ee_d_min_m:
            self._ee_d_min_m = inp.d_min
            found = self.ee_link_clearance_m(inp.d_min)
            self._link_clearance.ee_link_clearance_m = self.params.arm_clearance if found is None else found
        self._rows.clear()
        if self._self_clearance is not None:          # the box its rows may be left out for
            self._self_clearance.speed_box_rad_s = self._joint_box.speed_rad_s \
                if self.bound_constraints == self._joint_box.constraints else None
        for constraint in self.clearance_constraints:
            constraint.add_rows(inp, self._rows)
        m = self._fill_cost_and_rows(inp)
        self._fill_bounds(inp)
        if self.counters.record_solve_times:
            start = time.perf_counter()
            z, reason = self._solver.solve(self._p_mat, self._q_vec, self._workspace, m)
            self.counters.solve_times_s.append(time.perf_counter() - start)
        else:
            z, reason = self._solver.solve(self._p_mat, self._q_vec, self._workspace, m)
        if z is None:
            return self._infeasible(m, reason)
        slack = float(z[n])
        if inp.swept_rows:
            swept = self._solve_swept(inp, m, slack + SWEPT_STATIC_SLACK_TOLERANCE_M_S)
            if swept is not None:
                z = swept
        if slack > self.counters.max_slack_m_s:
            self.counters.max_slack_m_s = slack
        return ControlOutput(z[:n], slack=slack)

    def _solve_swept(self, inp: ControlInput, m: int, static_slack_max_m_s: float) -> np.ndarray | None:
        """The step again with the swept rows (ControlInput.swept_rows, d_s as the true-position
        rows') under their own slack (<= SWEPT_SLACK_MAX_M_S, weight `swept_slack_weight`), the m
        rows in the workspace held to the slack the ordinary step needed (static_slack_max [m/s]):
        the corridors ahead never cost the true-position rows any slack. qd (n,) [rad/s], or None
        (no swept row near, or infeasible: the ordinary step's qd stands)."""
        rows, angular, x_ee = self._swept_rows, inp.ee_angular_jacobian, inp.ee_position_world
        if angular is None or x_ee is None or inp.swept_rows is None:
            return None
        rows.clear()
        rows.set_ee_jacobians(inp.ee_jacobian, angular)
        self._link_clearance.queue_pair_rows(inp.swept_rows, x_ee.tolist(),
                                             [v.tolist() for v in inp.swept_velocities], rows)
        g_swept, h_swept = rows.rows()
        if not h_swept.size:
            return None
        views, ws = self._workspace.views(m), self._workspace
        g = np.vstack((views.g, g_swept))
        h = np.concatenate((views.h, h_swept))
        swept = np.zeros(h.size, dtype=bool)
        swept[m:] = True
        qd, _ = self._swept_qp.solve(self._p_qd, self._q_qd, g, h, swept, ws.lb_qd, ws.ub_qd, static_slack_max_m_s,
                                     SWEPT_SLACK_MAX_M_S)
        return qd

    def _infeasible(self, m: int, reason: str) -> ControlOutput:
        """The step's m rows admit no joint velocity within the slack. An outrun (`outrun_rows`,
        near the link) is a protective stop; with a moving obstacle in the rows otherwise, the arm
        evades (control.evasion): the moving obstacles' rows may give way by up to
        EVADE_SLACK_MAX_M_S (the least violation the weights find: holding still would let the
        obstacle come on), the static ones keep sigma_max -- unless that is a pinch (`_pinched`):
        a protective stop too. If the evading step is infeasible as well, a safe stop."""
        n, rows, ws = self.spec.num_joints, self._rows, self._workspace
        v_obs = np.concatenate((rows.v_obs[:rows.count], np.zeros(len(rows.float_rows)), rows.point_v_obs))
        views = ws.views(m)
        p = self.params
        near_m_s = p.approach_gain * OUTRUN_NEAR_M / p.influence_margin
        outrun = bool(np.any(outrun_rows(views.g, views.h, v_obs, ws.lb_qd, ws.ub_qd, p.slack_max, near_m_s)))
        moving = v_obs != 0.0
        if not outrun and np.any(moving):
            qd, slack = self._evading.solve(self._p_qd, self._q_qd, views.g, views.h, moving, ws.lb_qd, ws.ub_qd,
                                            p.slack_max, EVADE_SLACK_MAX_M_S)
            pinch_m_s = p.approach_gain * PINCH_NEAR_M / p.influence_margin
            if qd is not None and slack > p.slack_max and self._pinched(views.g, views.h, v_obs, qd, pinch_m_s):
                self.counters.safe_stops += 1
                return ControlOutput(np.zeros(n), safe_stop=True, reason=PINCH_REASON, outrun=True)
            if qd is not None:
                self.counters.evasions += 1
                return ControlOutput(qd, slack=slack, reason=EVADE_REASON)
        self.counters.safe_stops += 1
        return ControlOutput(np.zeros(n), safe_stop=True, reason=OUTRUN_REASON if outrun else reason, outrun=outrun)

    def _pinched(self, g: np.ndarray, h_m_s: np.ndarray, v_obs_m_s: np.ndarray, qd_rad_s: np.ndarray,
                 near_m_s: float) -> bool:
        """Whether the evading step qd (n,) [rad/s] is a pinch: it leaves a near pair (damper term
        below near_m_s [m/s]: PINCH_NEAR_M beyond d_s) of an obstacle closing in (n^T v_obs > 0) violated by more than
        sigma_max -- the static rows (within sigma_max) and the joint box leave the link no way
        out fast enough -- while the same rows with every obstacle held still are feasible (not a
        wedge). Rows g (m, n), h (m,) [m/s], v_obs (m,) [m/s] as in `outrun_rows`."""
        p, ws = self.params, self._workspace
        static = h_m_s + v_obs_m_s
        behind = (v_obs_m_s > 0.0) & (static < near_m_s) & (g @ qd_rad_s > h_m_s + p.slack_max)
        if not np.any(behind):
            return False
        still, _ = self._evading.solve(self._p_qd, self._q_qd, g, static, np.zeros(h_m_s.size, dtype=bool),
                                       ws.lb_qd, ws.ub_qd, p.slack_max, p.slack_max)
        return still is not None


def outrun_rows(g: np.ndarray, h_m_s: np.ndarray, v_obs_m_s: np.ndarray, lower_rad_s: np.ndarray,
                upper_rad_s: np.ndarray, slack_max_m_s: float, near_m_s: float = math.inf) -> np.ndarray:
    """Which clearance rows g qd <= h (g (m, n), h (m,) [m/s]) are outruns (m,) bool: no joint
    velocity in the box [lower, upper] (n,) [rad/s] meets the row even with the whole slack, yet
    one would if the obstacle stood still -- its closing speed n^T v_obs (m,) [m/s] > 0, already
    in h, is more than the arm can make up -- and the pair is near: its damper term
    xi (d - d_s) / (d_i - d_s) = h + n^T v_obs is below near_m_s [m/s]. (An infeasible step with
    no outrun row is a wedge: rows that fight each other, or a link already inside its clearance;
    the QP's safe stop holds the arm for that step and the trial goes on.)"""
    lowest = np.sum(np.minimum(g * lower_rad_s, g * upper_rad_s), axis=1)    # min of g qd over the box
    static = h_m_s + v_obs_m_s
    out: np.ndarray = (v_obs_m_s > 0.0) & (lowest > h_m_s + slack_max_m_s) \
        & (lowest <= static + slack_max_m_s) & (static < near_m_s)
    return out


class CostAndRowStack:
    """One matrix product gives the QP's cost and its point rows: with J_6 = [J_ee; A] (6, n)
    (A the EE's angular Jacobian) and the stack S = [[J_ee^T, 0] (n, 6); [-v_des^T, 0] (1, 6);
    the point rows' (n_k, (p_k - x_ee) x n_k) (k, 6)], S J_6 = [J^T J; -(J^T v_des)^T; n_k^T J_p,k]
    (the zero columns drop A). The point rows' joint masks are applied by the caller."""

    def __init__(self, num_joints: int, capacity: int = INITIAL_STACK_ROWS) -> None:
        self._n = num_joints
        self._allocate(capacity)
        self._jac_6 = np.zeros((6, num_joints))
        self._no_angular = np.zeros((3, num_joints))

    def _allocate(self, capacity: int) -> None:
        n = self._n
        self._stack = np.zeros((n + 1 + capacity, 6))
        self._flat = self._stack.reshape(-1)                      # a view: the point rows' floats go here
        self._jac_t = self._stack[:n, :3]                         # J_ee^T's place (n, 3)
        self._minus_v = self._stack[n, :3]                        # -v_des's place (3,)
        self._buffer = FloatBuffer(self._stack)
        """The stack's memory: -v_des and the point rows' floats are written there in one call."""

    def product(self, jac: np.ndarray, angular: np.ndarray | None, v_des_m_s: np.ndarray,
                terms: list[float], jac_6: np.ndarray | None = None) -> np.ndarray:
        """S J_6 (n + 1 + k, n) for J_ee (3, n), A (3, n) (None: no point rows), v_des (3,)
        [m/s] and the k point rows' terms, 6 floats each, flat (RowBuffer.point_terms); jac_6,
        when given, is [J_ee; A] (6, n) already stacked (no copy)."""
        n, k = self._n, len(terms) // 6
        if k and angular is None:
            raise ValueError("point rows need the EE's angular Jacobian")
        if n + 1 + k > self._stack.shape[0]:
            old = self._stack[:n + 1].copy()
            self._allocate(max(k, 2 * (self._stack.shape[0] - n - 1)))
            self._stack[:n + 1] = old
        self._jac_t[:] = jac.T
        if k:                     # -v_des, the row's zeros, then the point rows (np.negative's values)
            v0, v1, v2 = v_des_m_s.tolist()
            self._buffer.write(6 * n, [-v0, -v1, -v2, 0.0, 0.0, 0.0, *terms])
        else:
            np.negative(v_des_m_s, out=self._minus_v)
        if jac_6 is None:
            jac_6 = self._jac_6
            np.concatenate((jac, self._no_angular if angular is None else angular), out=jac_6)
        out: np.ndarray = self._stack[:n + 1 + k] @ jac_6
        return out
