"""Whole-arm validity of a configuration at the arm clearance: convex hulls first, meshes near the margin.

A configuration q is valid when it is inside the joint limits, the EE point keeps d_min
(less the QP's hard margin) from every obstacle surface, every link keeps `arm_clearance`
and the EE link keeps `ee_link_clearance` (all [m], mesh distances). The links' convex hulls
(Pinocchio + coal, no PyBullet) are within HULL_EXCESS_M above PyBullet's mesh distance, so a
hull answer that far beyond the clearance proves the mesh clear and one below it proves it not;
only configurations whose hulls land in that 1.5 mm band pay for PyBullet's mesh query. The hull
answers are two margin levels of robots/hull_margins.py (one C++ collision call each: the
clearance plus HULL_EXCESS_M, then the clearance itself, the EE point in the same call). The
checker owns its own kinematic ArmSimulation (its own PyBullet client) for the mesh queries:
checking never moves the trial's arm. Obstacles are taken as they are when the checker is
built; `sync(obstacles)` takes them where they are now (a plan is for the scene now: the moving
suite's obstacles have moved since t = 0). `first_invalid(states, relaxed)` checks a motion's
states in order with the same answers and counters as `valid` on each, the outer level of
whole batches in one C++ call (`HullMargins.clear_batch`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.obstacles import Obstacle
from ..core.robot_spec import RobotSpec
from ..robots import ArmSimulation
from ..robots.hull_distances import HULL_EXCESS_M, HullArm
from ..robots.hull_margins import HullMargins
from ..robots.urdf_files import loadable_urdf

CHECK_INFLATION_M = 0.005
"""Plans are checked this much [m] beyond the clearances: between two checked states the
clearance may dip by a few mm (the motion is checked at a finite resolution)."""
RELAXED_BELOW_M = 0.004
"""Near a plan's start and goal (where the arm stalled, wedged at its clearances) states may
come this much [m] inside the clearances -- or, if the arm already is deeper, as deep as it is
less RELAXED_EXTRA_M: the arm must be able to leave where it is."""
RELAXED_EXTRA_M = 0.001
RELAXED_EE_POINT_M = 0.006
"""In the relaxed zone the EE point may come this much [m] inside d_min."""
RECHECK_SLACK_M = 0.001
"""A re-checked state may come this much [m] deeper than the relaxed zone allows."""
FIRST_BATCH = 4
"""`first_invalid` asks the hulls for this many states first, then twice as many each time."""
EE_POINT_MARGIN_M = 0.003
"""The EE point may come this much [m] inside d_min (the QP's hard margin, control/qp.py)."""


@dataclass
class CheckCounters:
    """How many configurations were checked, and how many needed the mesh query."""

    checks: int = 0
    mesh_checks: int = 0
    hull_checks: int = 0


class ArmClearanceChecker:
    """`valid(q)`: see the module docstring. Clearances in [m]."""

    def __init__(self, obstacles: Sequence[Obstacle], d_min_m: float, arm_clearance_m: float,
                 ee_link_clearance_m: float, inflation_m: float = CHECK_INFLATION_M,
                 spec: RobotSpec | None = None) -> None:
        self.obstacles = [o.clone() for o in obstacles]
        self.sim = ArmSimulation(self.obstacles, "kinematic", spec=spec)
        self.hulls = HullArm(self.obstacles, loadable_urdf(self.sim.spec), self.sim.spec.ee_link)
        self._hulls_now: HullArm | None = None
        self._is_ee_link = self.sim.spec.ee_body_mask[:self.hulls.num_links]
        self._ee_mask = self.sim.spec.ee_body_mask
        self.d_min_m = d_min_m
        self.arm_clearance_m = arm_clearance_m
        self.ee_link_clearance_m = ee_link_clearance_m
        self.inflation_m = inflation_m
        self.relaxed_shift_m = -RELAXED_BELOW_M
        self._relaxed_for = b""
        """q's bytes the relaxed zone was last set for (empty: none since the obstacles were set)."""
        self.counters = CheckCounters()
        self._lower = self.sim.spec.joint_lower_rad
        self._upper = self.sim.spec.joint_upper_rad
        self.margins = HullMargins(self.obstacles, loadable_urdf(self.sim.spec), self.sim.spec.ee_link)
        for _ in range(4):                   # (strict, relaxed) x (clearance + HULL_EXCESS_M, clearance)
            self.margins.level(np.zeros(self.margins.num_links), 0.0)
        self._set_levels(relaxed=False)
        self._set_levels(relaxed=True)
        for level in (0, 2):                 # the outer levels, asked in batches by `first_invalid`
            self.margins.prepare_batch(level)

    def _needs(self, relaxed: bool) -> tuple[float, float]:
        """The arm's and the EE link's clearance [m] a state must keep (`relaxed`: near a plan's ends)."""
        shift = self.relaxed_shift_m if relaxed else self.inflation_m
        return self.arm_clearance_m + shift, max(self.ee_link_clearance_m + shift, 0.0)

    def _set_levels(self, relaxed: bool) -> None:
        """The margin levels of `valid` (levels 0, 1 strict; 2, 3 relaxed)."""
        arm_m, ee_m = self._needs(relaxed)
        need = np.where(self._is_ee_link, ee_m, arm_m)                       # (L,) [m]
        point_m = self.d_min_m - (RELAXED_EE_POINT_M if relaxed else EE_POINT_MARGIN_M)
        first = 2 if relaxed else 0
        self.margins.set_level(first, need + HULL_EXCESS_M, point_m)
        self.margins.set_level(first + 1, need, point_m)

    def _links_clear(self, links: np.ndarray, distance: np.ndarray, arm_m: float, ee_m: float) -> bool:
        keep = links >= 0
        need = np.where(self._ee_mask[links[keep]], ee_m, arm_m)
        return bool(np.all(distance[keep] >= need))

    def relax_for(self, q_rad: np.ndarray) -> None:
        """Set the relaxed zone's depth so that q [rad] (where the arm is) passes it (the mesh
        query once per configuration and obstacle set: planning stages relax for the same q)."""
        key = np.asarray(q_rad, dtype=float).tobytes()
        if key != self._relaxed_for:
            margin = self.margin_m(q_rad, RELAXED_BELOW_M)
            self._relaxed_for = key
            shift = min(-RELAXED_BELOW_M, margin - RELAXED_EXTRA_M)
            if shift != self.relaxed_shift_m:
                self.relaxed_shift_m = shift
                self._set_levels(relaxed=True)

    def valid(self, q_rad: np.ndarray, relaxed: bool = False) -> bool:
        """Whether q [rad] (n,) keeps every clearance plus the inflation (`relaxed`: less
        RELAXED_BELOW_M instead): the link hulls first, the mesh when a hull lands within
        HULL_EXCESS_M beyond its requirement."""
        self.counters.checks += 1
        if np.any(q_rad < self._lower) or np.any(q_rad > self._upper):
            return False
        self.counters.hull_checks += 1
        if self.margins.clear(2 if relaxed else 0, q_rad):
            return True
        return self._valid_near(q_rad, relaxed)

    def first_invalid(self, states_rad: np.ndarray, relaxed: np.ndarray) -> int:
        """The index of the first row of states [rad] (k, n) that `valid` (relaxed per `relaxed`
        (k,) bool) rejects, k when none: the same answers and counters as `valid` called on each
        row in turn until it rejects one, the outer hull level asked for the whole batch in one
        call (HullMargins.clear_batch)."""
        states = np.asarray(states_rad, dtype=float).reshape(-1, len(self._lower))
        k, start, size = len(states), 0, FIRST_BATCH
        if k <= size:
            return self._first_invalid_in(states, relaxed)
        while start < k:                     # batches of doubling size: an early failure wastes little
            stop = min(k, start + size)
            bad = self._first_invalid_in(states[start:stop], relaxed[start:stop])
            if bad < stop - start:
                return start + bad
            start, size = stop, 2 * size
        return k

    def _first_invalid_in(self, states: np.ndarray, relaxed: np.ndarray) -> int:
        """`first_invalid` of one batch (k, n), the outer level in one call per relaxation."""
        k = len(states)
        same = bool(relaxed[0]) if k and (relaxed.all() or not relaxed.any()) else None
        if same is not None and not ((states < self._lower).any() or (states > self._upper).any()):
            clear = self.margins.clear_batch(2 if same else 0, states) if k > 1 else \
                np.array([self.margins.clear(2 if same else 0, states[0])])
            if clear.all():                  # the common case: every state inside the limits and clear
                self.counters.checks += k
                self.counters.hull_checks += k
                return k
            return self._first_invalid_after(states, relaxed, np.ones(k, dtype=bool), clear)
        inside = ~(np.any(states < self._lower, axis=1) | np.any(states > self._upper, axis=1))   # (k,)
        clear = np.zeros(k, dtype=bool)
        for level, wanted in ((0, False), (2, True)):
            rows = np.flatnonzero(inside & (relaxed == wanted))
            if len(rows) == 1:               # one state: the single query is cheaper than a batch
                clear[rows[0]] = self.margins.clear(level, states[rows[0]])
            elif len(rows) > 1:
                clear[rows] = self.margins.clear_batch(level, states[rows])
        return self._first_invalid_after(states, relaxed, inside, clear)

    def _first_invalid_after(self, states: np.ndarray, relaxed: np.ndarray, inside: np.ndarray,
                             clear: np.ndarray) -> int:
        """`first_invalid` of a batch (k, n) whose states inside the limits and clearing the outer
        level are known ((k,) bool each): the others asked in turn, the counters kept."""
        k, done = len(states), 0
        for i in np.flatnonzero(~clear).tolist():
            self.counters.checks += i - done + 1
            self.counters.hull_checks += i - done + (1 if inside[i] else 0)
            done = i + 1
            if not inside[i] or not self._valid_near(states[i], bool(relaxed[i])):
                return int(i)
        self.counters.checks += k - done
        self.counters.hull_checks += k - done
        return k

    def _valid_near(self, q_rad: np.ndarray, relaxed: bool) -> bool:
        """`valid` of q [rad] inside the joint limits whose hulls do not clear the outer level:
        the inner level, then the mesh in the band between them."""
        if not self.margins.clear(3 if relaxed else 1, q_rad):
            return False
        self.counters.mesh_checks += 1
        arm_m, ee_m = self._needs(relaxed)
        self.sim.reset(q_rad)
        links, _, distance, _, _ = self.sim.arm_proximity_arrays(max(arm_m, ee_m))
        return self._links_clear(links, distance, arm_m, ee_m)

    def valid_now(self, q_rad: np.ndarray, obstacles: Sequence[Obstacle]) -> bool:
        """Whether q [rad] (n,) is clear of `obstacles` (as they are at the time checked: a
        tracked plan's re-check) on the link hulls alone: every link at its clearance less
        the relaxed zone's depth and RECHECK_SLACK_M (a plan's states near its ends may be that
        deep, by construction), the EE point at d_min less RELAXED_EE_POINT_M."""
        if self._hulls_now is None:
            self._hulls_now = HullArm(obstacles, loadable_urdf(self.sim.spec), self.sim.spec.ee_link)
        else:
            self._hulls_now.set_obstacles(obstacles)
        hulls = self._hulls_now
        hulls.place(q_rad)
        x = hulls.ee_position_world()
        if any(o.surface_distance_m(x) < self.d_min_m - RELAXED_EE_POINT_M for o in obstacles):
            return False
        shift = min(self.relaxed_shift_m, 0.0) - RECHECK_SLACK_M
        need = np.where(self._is_ee_link, max(self.ee_link_clearance_m + shift, 0.0), self.arm_clearance_m + shift)
        return bool(np.all(hulls.link_distances(float(np.max(need))) >= need))

    def margin_m(self, q_rad: np.ndarray, within_m: float) -> float:
        """The smallest link clearance less its requirement, in m, at q [rad] (mesh distances of
        the pairs nearer than `within_m` beyond the clearance; within_m when none is)."""
        self.sim.reset(q_rad)
        links, _, distance, _, _ = self.sim.arm_proximity_arrays(self.arm_clearance_m + within_m)
        keep = links >= 0
        need = np.where(self._ee_mask[links[keep]], self.ee_link_clearance_m, self.arm_clearance_m)
        return float(min(np.min(distance[keep] - need), within_m)) if np.any(keep) else within_m

    def sync(self, obstacles: Sequence[Obstacle]) -> None:
        """Check against `obstacles` as they are now (a new kinematic simulation when any has
        moved from where the checker holds it; nothing when none has)."""
        moved = len(obstacles) != len(self.obstacles) or any(
            not np.array_equal(a.center_world, b.center_world) for a, b in zip(obstacles, self.obstacles))
        if not moved:
            return
        self.sim.close()
        self.obstacles = [o.clone() for o in obstacles]
        self.sim = ArmSimulation(self.obstacles, "kinematic", spec=self.sim.spec)
        self.hulls.set_obstacles(self.obstacles)
        self.margins.set_obstacles(self.obstacles)
        self._relaxed_for = b""

    def close(self) -> None:
        """Disconnect the checker's PyBullet client."""
        self.sim.close()
