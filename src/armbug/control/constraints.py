"""Control constraints as objects: each adds its joint-velocity bounds or its inequality rows
(G qd <= h) for one step, and a controller composes them with one solve (after mink's Limits).

    JointSpeedLimit     |qd_i| <= safety x datasheet speed            bounds [rad/s]
    JointPositionLimit  velocity damper towards the position limits   bounds [rad/s]
    LinkClearance       velocity damper per link-obstacle pair        rows, slack-relaxed
    EeClearance         the EE point's own d_min damper               rows, slack-relaxed
    SelfClearance       velocity damper per non-adjacent link pair    rows, slack-relaxed
"""

from __future__ import annotations

import math
from abc import ABC

import numpy as np

from ..core.iiwa import IIWA14, RobotSpec
from .base import ControlInput, PairRow, ProximityArrays
from .limits import POSITION_DAMPER_GAIN_1_S, POSITION_MARGIN_RAD, SPEED_LIMIT_SAFETY

INITIAL_ROWS = 32
"""Rows preallocated by a RowBuffer; it doubles when a step needs more."""
MASK_CACHE_SIZE = 256
"""At most this many link sequences' masks are kept by a RowBuffer (then it starts afresh)."""
TOUCH_EPS_M = 1e-9
"""Closer than this [m] a link touches the obstacle: no normal direction, the slack takes it."""


class RowBuffer:
    """Preallocated inequality rows G qd <= h: g (capacity, n) [dimensionless per rad/s],
    h (capacity,) [m/s]; `count` rows are in use this step.

    Point rows -n^T J_p qd <= h (n a unit normal (3,), J_p (3, n) the linear Jacobian of a point
    p on a link) are queued as Python floats in `point_terms`, `point_links` and `point_h`
    (`add_point_row`): n^T J_p = [n, (p - x_ee) x n]^T [J_ee; A], masked to the joints that move
    p's link (see LinkClearance), with J_ee, A the EE's linear and angular Jacobians
    (`set_ee_jacobians`). `rows` writes them with one product; the QP controller instead reads
    the queue into its own cost-and-rows product (qp.CostAndRowStack), the same arithmetic.

    Rows computed on Python floats are queued whole (`add_float_row`: `float_rows`, `float_h`,
    no obstacle term) and written after the `take` rows, before the point rows."""

    def __init__(self, num_joints: int, capacity: int = INITIAL_ROWS,
                 link_joint_count: tuple[int, ...] | None = None) -> None:
        self.g = np.zeros((capacity, num_joints))
        self.h = np.zeros(capacity)
        self.count = 0
        counts = tuple(range(1, num_joints + 1)) if link_joint_count is None else link_joint_count
        # minus_moves[l, j] = -1.0 if joint j moves link l, else 0.0; [-1] is the fixed base.
        self.minus_moves = np.array([[-1.0 if j < count else 0.0 for j in range(num_joints)] for count in counts]
                                    + [[0.0] * num_joints])           # (links + 1, n)
        self._masks: dict[tuple[int, ...], np.ndarray] = {}
        """point_masks by the rows' links (a step's links are mostly the last step's)."""
        self._jac_6 = np.zeros((6, num_joints))                 # [J_ee; A] of the queued rows
        self._ee_jacobians: tuple[np.ndarray, np.ndarray] | None = None
        self.point_terms: list[float] = []
        """Queued rows, 6 floats each, flat: n (3) [1], (p - x_ee) x n (3) [m]."""
        self.point_links: list[int] = []
        """Each queued row's link (-1 the base): its joint mask is minus_moves[link]."""
        self.point_h: list[float] = []
        """Their right-hand sides [m/s]."""
        self.v_obs = np.zeros(capacity)
        """Each written row's obstacle term n^T v_obs [m/s] (how fast the obstacle closes in on
        the point; already subtracted from h), for telling an outrun from a wedge."""
        self.point_v_obs: list[float] = []
        """The queued point rows' n^T v_obs [m/s]."""
        self.float_rows: list[list[float]] = []
        """Queued whole rows of G (n floats each), still obstacles' (n^T v_obs = 0)."""
        self.float_h: list[float] = []
        """Their right-hand sides [m/s]."""

    def clear(self) -> None:
        """Start a new step with no rows."""
        self.count = 0
        self.float_rows.clear()
        self.float_h.clear()
        self.point_terms.clear()
        self.point_links.clear()
        self.point_h.clear()
        self.point_v_obs.clear()

    def take(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Views of the next k rows of g (k, n) and h (k,), to be filled by the caller."""
        end = self.count + k
        if end > self.h.size:
            grow = max(end, 2 * self.h.size)
            g, h, v = np.zeros((grow, self.g.shape[1])), np.zeros(grow), np.zeros(grow)
            g[:self.count], h[:self.count], v[:self.count] = self.g[:self.count], self.h[:self.count], \
                self.v_obs[:self.count]
            self.g, self.h, self.v_obs = g, h, v
        start, self.count = self.count, end
        self.v_obs[start:end] = 0.0
        return self.g[start:end], self.h[start:end]

    def set_ee_jacobians(self, linear: np.ndarray, angular: np.ndarray) -> None:
        """The EE's linear (3, n) and angular (3, n) Jacobians the queued point rows use."""
        self._ee_jacobians = (linear, angular)

    def add_point_row(self, terms: tuple[float, ...], link: int, h_m_s: float, v_obs_m_s: float = 0.0) -> None:
        """Queue the row -[n, (p - x_ee) x n]^T [J_ee; A] (masked to `link`'s joints) qd <= h
        [m/s]; `terms` is (n, (p - x_ee) x n) (6,); v_obs the obstacle's n^T v [m/s] in h."""
        self.point_terms.extend(terms)
        self.point_links.append(link)
        self.point_h.append(h_m_s)
        self.point_v_obs.append(v_obs_m_s)

    def point_masks(self) -> np.ndarray:
        """The queued rows' joint masks (k, n): -1 where the joint moves the row's point, else 0
        (read-only: kept for the next step with the same links)."""
        key = tuple(self.point_links)
        found = self._masks.get(key)
        if found is None:
            if len(self._masks) >= MASK_CACHE_SIZE:
                self._masks.clear()
            found = self._masks[key] = self.minus_moves[self.point_links]
            found.flags.writeable = False
        return found

    def _flush_point_rows(self) -> None:
        """Write the queued point rows with J_6 = [J_ee; A] (6, n): one product, one mask."""
        if self._ee_jacobians is None:
            raise ValueError("point rows queued without set_ee_jacobians")
        np.concatenate(self._ee_jacobians, out=self._jac_6)
        table = np.array(self.point_terms).reshape(-1, 6)                        # (m, 6)
        g, h = self.take(table.shape[0])
        np.matmul(table, self._jac_6, out=g)                                     # (m, n) n^T J_p
        g *= self.point_masks()                                                  # mask, negate
        h[:] = self.point_h
        self.v_obs[self.count - table.shape[0]:self.count] = self.point_v_obs
        self.point_terms.clear()
        self.point_links.clear()
        self.point_h.clear()
        self.point_v_obs.clear()

    def add_float_row(self, row: list[float], h_m_s: float) -> None:
        """Queue the row `row` (n,) qd <= h [m/s] (floats)."""
        self.float_rows.append(row)
        self.float_h.append(h_m_s)

    def _flush_float_rows(self) -> None:
        """Write the queued float rows (obstacle term 0)."""
        g, h = self.take(len(self.float_rows))
        g[:] = self.float_rows
        h[:] = self.float_h
        self.float_rows.clear()
        self.float_h.clear()

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows in use (the queued float rows, then the point rows, written first): G (count,
        n), h (count,) (views)."""
        if self.float_rows:
            self._flush_float_rows()
        if self.point_terms:
            self._flush_point_rows()
        return self.g[:self.count], self.h[:self.count]


class Constraint(ABC):  # noqa: B024 - every method has a do-nothing default; subclasses pick
    """One constraint on the joint velocity qd (n,) [rad/s] for one control step.

    A subclass overrides `bounds` (box bounds on qd), `add_rows` (rows of G qd <= h), or both."""

    def bounds(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower (n,), upper (n,) bounds on qd [rad/s] this step; None if none."""
        return None

    def add_rows(self, inp: ControlInput, rows: RowBuffer) -> None:
        """Append this step's rows of G qd <= h to `rows` (none by default)."""

    def intersect_bounds(self, inp: ControlInput, lower: np.ndarray, upper: np.ndarray) -> None:
        """Tighten lower (n,), upper (n,) [rad/s] in place by this step's `bounds`."""
        found = self.bounds(inp)
        if found is not None:
            np.maximum(lower, found[0], out=lower)
            np.minimum(upper, found[1], out=upper)


class JointSpeedLimit(Constraint):
    """|qd_i| <= safety x the spec's datasheet speed [rad/s]."""

    def __init__(self, spec: RobotSpec = IIWA14, safety: float = SPEED_LIMIT_SAFETY) -> None:
        self.limit_rad_s = spec.joint_speed_limit_rad_s           # (n,) datasheet [rad/s]
        self.safety = safety
        self._upper = self.limit_rad_s * safety
        self._lower = -self._upper
        self._limit_list = self.limit_rad_s.tolist()

    def bounds(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        return self._lower, self._upper

    def scale(self, qd_rad_s: np.ndarray) -> tuple[np.ndarray, float]:
        """qd scaled as a whole (direction kept) so no joint exceeds safety x its limit; and
        the scale (1 when already inside)."""
        ratio = max([abs(v) / s for v, s in zip(qd_rad_s.tolist(), self._limit_list)]) / self.safety
        if ratio <= 1.0:
            return qd_rad_s, 1.0
        return qd_rad_s / ratio, 1.0 / ratio


class JointPositionLimit(Constraint):
    """Velocity damper: towards a position limit (minus `margin_rad`) the speed is at most
    `gain_1_s` x the remaining room [rad/s], and one step of timestep_s cannot cross it.
    Always lower <= 0 <= upper, so a joint already outside the margin may only move back."""

    def __init__(self, spec: RobotSpec = IIWA14, margin_rad: float = POSITION_MARGIN_RAD,
                 gain_1_s: float = POSITION_DAMPER_GAIN_1_S) -> None:
        self._low_rad = spec.joint_lower_rad + margin_rad          # (n,)
        self._high_rad = spec.joint_upper_rad - margin_rad         # (n,)
        self._low_list, self._high_list = self._low_rad.tolist(), self._high_rad.tolist()
        self.gain_1_s = gain_1_s
        self.limits_rad = np.vstack([self._low_rad, self._high_rad])      # (2, n) [low; high]
        self._room = np.zeros_like(self.limits_rad)                       # (2, n) scratch
        self._signed_rate_dt_s = math.nan
        self._signed_rate_1_s = np.zeros((2, 1))                          # [rate; -rate]

    def velocity_bounds(self, q_rad: np.ndarray, timestep_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Lower (n,), upper (n,) joint-velocity bounds [rad/s] at q [rad]."""
        rate = min(self.gain_1_s, 1.0 / timestep_s)
        lower = np.minimum(-rate * (q_rad - self._low_rad), 0.0)
        upper = np.maximum(rate * (self._high_rad - q_rad), 0.0)
        return lower, upper

    def velocity_bound_lists(self, q_rad: np.ndarray, timestep_s: float) -> tuple[list[float], list[float]]:
        """`velocity_bounds` as lists of floats [rad/s] (the same arithmetic, without numpy's
        per-call cost at n = 7)."""
        rate = min(self.gain_1_s, 1.0 / timestep_s)
        lower = [min(-rate * (q - low), 0.0) for q, low in zip(q_rad.tolist(), self._low_list)]
        upper = [max(rate * (high - q), 0.0) for q, high in zip(q_rad.tolist(), self._high_list)]
        return lower, upper

    def bounds(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        return self.velocity_bounds(inp.q_rad, inp.timestep_s)

    def intersect_bounds(self, inp: ControlInput, lower: np.ndarray, upper: np.ndarray) -> None:
        """`velocity_bounds` intersected into lower, upper [rad/s] in place, both sides in one
        (2, n) pass: [rate (low - q); -rate (high - q)] capped at 0 is [lower; -upper]."""
        if inp.timestep_s != self._signed_rate_dt_s:
            rate = min(self.gain_1_s, 1.0 / inp.timestep_s)
            self._signed_rate_1_s[:, 0] = (rate, -rate)
            self._signed_rate_dt_s = inp.timestep_s
        room = self._room
        np.subtract(self.limits_rad, inp.q_rad, out=room)
        room *= self._signed_rate_1_s
        np.minimum(room, 0.0, out=room)
        np.maximum(lower, room[0], out=lower)
        np.negative(room[1], out=room[1])
        np.minimum(upper, room[1], out=upper)


class JointBox:
    """A JointSpeedLimit and a JointPositionLimit intersected in one pass: both keep
    lower <= 0 <= upper, so the intersection is the damper's bounds clipped to the speed box,
    [lower; upper] = clip(rate [low - q; high - q], [-speed; 0], [0; speed]) (2, n) [rad/s]."""

    def __init__(self, speed: JointSpeedLimit, position: JointPositionLimit) -> None:
        self.constraints: list[Constraint] = [speed, position]
        """The pair it stands for (a controller uses it while its bounds are exactly these)."""
        self._position = position
        self._limits_rad = position.limits_rad                                     # (2, n)
        speed_rad_s = speed.limit_rad_s * speed.safety                              # (n,)
        zeros = np.zeros_like(speed_rad_s)
        self._clip_low = np.vstack([-speed_rad_s, zeros])                           # (2, n)
        self._clip_high = np.vstack([zeros, speed_rad_s])                           # (2, n)
        self._room = np.zeros_like(self._limits_rad)                               # (2, n) scratch
        self._box = list(zip(*self._limits_rad.tolist(), speed_rad_s.tolist()))
        """Per joint (damper's low, high [rad], speed limit [rad/s]) as floats (`fill_bounds`)."""
        self.speed_rad_s: list[float] = speed_rad_s.tolist()
        """Per joint, |qd| [rad/s] within the box whatever q (the speed limit x its safety)."""

    def bound_lists(self, q_rad: np.ndarray, timestep_s: float) -> tuple[list[float], list[float]]:
        """The intersected bounds at q [rad] as floats, lower (n,) and upper (n,) [rad/s]: per joint
        the arithmetic of `fill` (room = limit - q, times the rate, clipped to the speed box) on
        Python floats (at n = 7 numpy's per-call cost is most of the time). Clipping by comparisons
        gives np.maximum/np.minimum's values: room is never nan (q is finite), and the clip values'
        zeros are +0.0 as a room of exactly 0 is."""
        rate = min(self._position.gain_1_s, 1.0 / timestep_s)
        lower, upper = [], []
        for q, (low, high, speed) in zip(q_rad.tolist(), self._box):
            a = (low - q) * rate
            lower.append(0.0 if a > 0.0 else (a if a > -speed else -speed))
            b = (high - q) * rate
            upper.append(speed if b > speed else (b if b > 0.0 else 0.0))
        return lower, upper

    def fill_bounds(self, q_rad: np.ndarray, timestep_s: float, bounds: np.ndarray) -> None:
        """Write `bound_lists` at q [rad] into bounds (2, n) = (lower; upper) [rad/s] in place."""
        bounds[0], bounds[1] = self.bound_lists(q_rad, timestep_s)

    def fill(self, q_rad: np.ndarray, timestep_s: float, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write the intersected bounds at q [rad] into lower (n,), upper (n,) [rad/s] (the
        damper's gain read from the JointPositionLimit now)."""
        room = self._room
        np.subtract(self._limits_rad, q_rad, out=room)
        room *= min(self._position.gain_1_s, 1.0 / timestep_s)
        np.maximum(room, self._clip_low, out=room)            # np.clip's wrapper costs ~2 us more
        np.minimum(room, self._clip_high, out=room)
        lower[:] = room[0]
        upper[:] = room[1]


class LinkClearance(Constraint):
    """Per link-obstacle pair within the influence distance: n^T J_p qd >= -xi (d - d_s) /
    (d_i - d_s) + n^T v_obs (relaxed by the slack), i.e. the row -n^T J_p qd <= ..., with n the
    unit normal from the obstacle to the link's closest point p and J_p (3, n) p's linear
    Jacobian. The EE link uses its own d_s (`ee_link_clearance_m`); the fixed base is skipped."""

    def __init__(self, arm_clearance_m: float, ee_link_clearance_m: float, influence_margin_m: float,
                 approach_gain_m_s: float, spec: RobotSpec = IIWA14) -> None:
        self.arm_clearance_m = arm_clearance_m
        self.ee_link_clearance_m = ee_link_clearance_m
        self.influence_margin_m = influence_margin_m
        self.approach_gain_m_s = approach_gain_m_s
        self.ee_links = frozenset(spec.ee_body_links)
        self._ee_mask = spec.ee_body_mask
        """The EE body's links (the EE link and what it carries rigidly): d_s = ee_link_clearance_m."""

    def add_rows(self, inp: ControlInput, rows: RowBuffer) -> None:
        """Queue a point row per pair within its influence distance (`queue_pair_rows`), or,
        without the EE's angular Jacobian, write the rows from ControlInput.point_jacobians."""
        if inp.ee_angular_jacobian is None or inp.ee_position_world is None:
            arrays = inp.proximity_arrays()
            if arrays is not None:
                self._add_rows_from_point_jacobians(inp, arrays, rows)
            return
        pairs = inp.pair_rows()
        if not pairs:
            return
        velocities = [v.tolist() for v in inp.obstacle_velocities]
        rows.set_ee_jacobians(inp.ee_jacobian, inp.ee_angular_jacobian)
        self.queue_pair_rows(pairs, inp.ee_position_world.tolist(), velocities, rows)

    def queue_pair_rows(self, pairs: list[PairRow], x_ee: list[float], velocities: list[list[float]],
                         rows: RowBuffer) -> None:
        """For every pair within its influence distance (the base and touching pairs left out),
        queue (n, (p - x_ee) x n) with n the unit normal obstacle -> link point p, the link, and
        the row's right-hand side xi (d - d_s) / margin - n^T v_obs [m/s].

        With the EE's linear Jacobian J_ee and joint axes a_j (the angular Jacobian's columns),
        joint j moves p at J_ee[:, j] + a_j x (p - x_ee), so n^T J_p = [n, (p - x_ee) x n]^T
        [J_ee; A], masked to the joints before p's link."""
        x0, x1, x2 = x_ee
        gain = self.approach_gain_m_s / self.influence_margin_m
        ee_links, margin = self.ee_links, self.influence_margin_m
        reach_ee, reach_arm = self.ee_link_clearance_m + margin, self.arm_clearance_m + margin
        d_s_ee, d_s_arm = self.ee_link_clearance_m, self.arm_clearance_m
        extend, links_append = rows.point_terms.extend, rows.point_links.append
        h_append, v_append = rows.point_h.append, rows.point_v_obs.append
        sqrt = math.sqrt
        for link_index, obstacle_index, d, p0, p1, p2, o0, o1, o2 in pairs:
            link = int(link_index)
            if link in ee_links:
                if d >= reach_ee:
                    continue
                d_s = d_s_ee
            else:
                if d >= reach_arm:
                    continue
                d_s = d_s_arm
            if link < 0:
                continue
            n0, n1, n2 = p0 - o0, p1 - o1, p2 - o2
            length = sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if length <= TOUCH_EPS_M:
                continue
            n0, n1, n2 = n0 / length, n1 / length, n2 / length
            r0, r1, r2 = p0 - x0, p1 - x1, p2 - x2
            extend((n0, n1, n2, r1 * n2 - r2 * n1, r2 * n0 - r0 * n2, r0 * n1 - r1 * n0))
            links_append(link)
            if velocities:
                v0, v1, v2 = velocities[int(obstacle_index)]
                closing = n0 * v0 + n1 * v1 + n2 * v2
                h_append(gain * (d - d_s) - closing)
                v_append(closing)
            else:                  # still obstacles: closing is a zero (either sign), h the same value
                h_append(gain * (d - d_s))
                v_append(0.0)

    def _add_rows_from_point_jacobians(self, inp: ControlInput, arrays: ProximityArrays,
                                       rows: RowBuffer) -> None:
        """The same rows from ControlInput.point_jacobians (m, 3, n) (no angular Jacobian given)."""
        if inp.point_jacobians is None:
            raise ValueError("LinkClearance needs ee_angular_jacobian or point_jacobians")
        links, obstacles, distance, on_link, on_obstacle = arrays
        d_s = np.where(self._ee_mask[links], self.ee_link_clearance_m, self.arm_clearance_m)
        normal = on_link - on_obstacle                                            # (m, 3)
        length = np.sqrt(np.sum(normal * normal, axis=1))
        keep = (links >= 0) & (distance < d_s + self.influence_margin_m) & (length > TOUCH_EPS_M)
        if not keep.any():
            return
        normal = normal[keep] / length[keep, None]
        jac = inp.point_jacobians(links[keep], on_link[keep])                    # (m, 3, n)
        g, h = rows.take(int(keep.sum()))
        g[:] = -np.einsum("ij,ijk->ik", normal, jac)
        h[:] = self.approach_gain_m_s * (distance[keep] - d_s[keep]) / self.influence_margin_m
        if inp.obstacle_velocities:
            closing = np.sum(normal * np.asarray(inp.obstacle_velocities)[obstacles[keep]], axis=1)
            h -= closing
            rows.v_obs[rows.count - closing.size:rows.count] = closing


class EeClearance(Constraint):
    """The EE point's damper against each obstacle surface (ControlInput.ee_clearances):
    within d_min + `influence_m` it approaches at most at xi (d - d_hard) / (d_i - d_hard) and
    never closer than d_hard = d_min - `hard_margin_m` (relaxed by the slack)."""

    def __init__(self, influence_m: float, hard_margin_m: float, approach_gain_m_s: float,
                 spec: RobotSpec = IIWA14) -> None:
        self.influence_m = influence_m
        self.ee_link_index = spec.ee_link_index
        self.hard_margin_m = hard_margin_m
        self.approach_gain_m_s = approach_gain_m_s

    def add_rows(self, inp: ControlInput, rows: RowBuffer) -> None:
        """One row per obstacle within d_min + influence: the EE point's -n^T J_ee qd <= h, queued
        as a point row (p = x_ee, every joint moves it) when the angular Jacobian is given."""
        if inp.d_min is None or not inp.ee_clearances:
            return
        d_hard = inp.d_min - self.hard_margin_m
        d_i = inp.d_min + self.influence_m
        gain = self.approach_gain_m_s / (d_i - d_hard)
        angular = inp.ee_angular_jacobian
        queue = angular is not None
        if angular is not None:
            rows.set_ee_jacobians(inp.ee_jacobian, angular)
        for k, (distance, normal) in enumerate(inp.ee_clearances):
            if distance >= d_i:
                continue
            n0, n1, n2 = normal
            v_obs = 0.0
            if inp.obstacle_velocities:
                v0, v1, v2 = inp.obstacle_velocities[k].tolist()
                v_obs = n0 * v0 + n1 * v1 + n2 * v2
            h_m_s = gain * (distance - d_hard) - v_obs
            if queue:
                rows.add_point_row((n0, n1, n2, 0.0, 0.0, 0.0), self.ee_link_index, h_m_s, v_obs)
                continue
            g, h = rows.take(1)
            np.matmul(np.asarray(normal, dtype=float), inp.ee_jacobian, out=g[0])
            np.negative(g[0], out=g[0])
            h[0] = h_m_s
            rows.v_obs[rows.count - 1] = v_obs


SELF_START_MARGIN_M = 0.005
"""A link pair nearer than its d_s at the first step may not come nearer than it was less this [m]."""
SELF_ROW_ROUNDOFF_M = 1e-12
"""A bound [m] on the round-off of a self row's entry for a joint that moves both links (the
difference of two equal columns of magnitude ~1 m: ~1e-16 m; this allows arms a thousand times
larger), per rad/s of that joint."""


class SelfClearance(Constraint):
    """Per non-adjacent link pair (ControlInput.self_rows: PyBullet's meshes in a trial, rows with
    their unit normal b -> a; or capsule rows, the normal from the points) within
    d_s + `influence_margin_m`: n^T (J_a - J_b) qd >= -xi (d - d_s) / margin, with n the unit
    normal from b's closest point to a's and J_a, J_b the points' Jacobians: the pair's distance
    shrinks at most at the damper's rate. d_s = `self_clearance_m`, or for a pair already nearer at
    its first step, its distance then less SELF_START_MARGIN_M (it may not come nearer)."""

    def __init__(self, self_clearance_m: float, influence_margin_m: float, approach_gain_m_s: float,
                 link_joint_count: tuple[int, ...] | None = None) -> None:
        self.self_clearance_m = self_clearance_m
        self.influence_margin_m = influence_margin_m
        self.approach_gain_m_s = approach_gain_m_s
        self._floor_m: dict[tuple[int, int], float] = {}
        self._first = True
        self._joints_moving: dict[int, int] | None = None
        """Per link (-1 the root): how many joints move it (RobotSpec.link_joint_count), when given:
        then mesh rows are built on floats from the EE's Jacobians (`_add_mesh_rows_on_floats`)."""
        if link_joint_count is not None:
            self._joints_moving = {-1: 0, **dict(enumerate(link_joint_count))}
        self.speed_box_rad_s: list[float] | None = None
        """Per joint, a bound on |qd| [rad/s] that this step's joint box keeps (the QP sets it while
        its bounds are the speed limits and position dampers; None: none known). With it, the float
        path leaves out a row that no qd in the box can make bind (`_add_mesh_rows_on_floats`)."""

    def radius_m(self) -> float:
        """Pairs nearer than this [m] must be in ControlInput.self_rows."""
        return self.self_clearance_m + self.influence_margin_m

    def add_rows(self, inp: ControlInput, rows: RowBuffer) -> None:
        pairs = inp.self_rows
        if self._first:
            self._first = False
            for a, b, d, *_ in pairs or ():
                if d < self.self_clearance_m + SELF_START_MARGIN_M:
                    self._floor_m[(int(a), int(b))] = d - SELF_START_MARGIN_M
        if not pairs or inp.point_jacobians is None:
            return
        keep = []
        reach, floors = self.self_clearance_m + self.influence_margin_m, self._floor_m
        with_normals = True
        for a, b, d, *points in pairs:
            if floors:
                d_s = min(self.self_clearance_m, floors.get((int(a), int(b)), math.inf))
                if d < d_s + self.influence_margin_m:
                    keep.append((int(a), int(b), d, d_s, points))
                    with_normals = with_normals and len(points) >= 9
            elif d < reach:
                keep.append((int(a), int(b), d, self.self_clearance_m, points))
                with_normals = with_normals and len(points) >= 9
        if not keep:
            return
        if with_normals and self._joints_moving is not None and inp.ee_angular_jacobian is not None \
                and inp.ee_position_world is not None:
            self._add_mesh_rows_on_floats(keep, inp.ee_jacobian, inp.ee_angular_jacobian, inp.ee_position_world,
                                          rows, inp.ee_jacobian_6)
            return
        links = np.array([k[0] for k in keep] + [k[1] for k in keep])
        on_ab = np.array([k[4][:3] for k in keep] + [k[4][3:6] for k in keep])      # (2m, 3): on a, then on b
        jac = inp.point_jacobians(links, on_ab)                                # (2m, 3, n)
        m = len(keep)
        if all(len(k[4]) >= 9 for k in keep):         # mesh rows: their own normals (b -> a; right when they overlap)
            normal = np.array([k[4][6:9] for k in keep])
        else:
            normal = on_ab[:m] - on_ab[m:]
            length = np.linalg.norm(normal, axis=1)
            normal = normal / np.maximum(length, TOUCH_EPS_M)[:, None]
            for i, k in enumerate(keep):
                if len(k[4]) >= 9:                    # a mesh row's own normal
                    normal[i] = k[4][6:9]
        g, h = rows.take(m)
        g[:] = -np.einsum("ij,ijk->ik", normal, jac[:m] - jac[m:])
        gap = np.array([k[2] - k[3] for k in keep])
        h[:] = self.approach_gain_m_s * gap / self.influence_margin_m

    def _add_mesh_rows_on_floats(self, keep: list[tuple[int, int, float, float, list[float]]], jac_ee: np.ndarray,
                                 angular: np.ndarray, x_ee: np.ndarray, rows: RowBuffer,
                                 jac_6: np.ndarray | None = None) -> None:
        """The kept mesh rows (a, b, d, d_s, [p_a (3), p_b (3), n_b->a (3)]) written with the point
        Jacobians made from the EE's linear Jacobian J_ee (3, n), its joint axes A (3, n) and its
        position x_ee (3,) [m] (jac_6, when given, is [J_ee; A] (6, n)): J_p[:, j] = J_ee[:, j] +
        a_j x (p - x_ee) for the joints that move p's link, else 0 (robots.iiwa / avoider.arm_model's
        `point_jacobians_at_world`). The same arithmetic as the array path, operation by operation,
        on Python floats (at one or two rows numpy's per-call cost is most of the time): the joints
        that move both points as the difference of their two columns (einsum sums from +0.0); a
        joint that moves one point only as that point's column (its product with the other's mask
        0.0 is a zero, which the sum from +0.0 absorbs: the same bits); a joint moving neither -0.0.

        With `speed_box_rad_s`, a row is left out when no qd in the box can make it bind: a joint
        moving both links moves them rigidly together (its entry is n^T a_j x (p_a - p_b), zero but
        for |(p_a - p_b) x n| and round-off, SELF_ROW_ROUNDOFF_M), so max |g qd| <= the sum of the
        other entries' |g_j| x box_j plus that bound x their box -- below h, the row is redundant
        (the QP's solution is the same) and its shared entries are not computed."""
        moving = self._joints_moving
        assert moving is not None
        if jac_6 is not None:
            j0, j1, j2, a0, a1, a2 = jac_6.tolist()
        else:
            (j0, j1, j2), (a0, a1, a2) = jac_ee.tolist(), angular.tolist()
        x0, x1, x2 = x_ee.tolist()
        n_joints = len(j0)
        gain = self.approach_gain_m_s
        margin = self.influence_margin_m
        box = self.speed_box_rad_s
        for a, b, d, d_s, points in keep:
            pa0, pa1, pa2, pb0, pb1, pb2, n0, n1, n2 = points[:9]
            ra0, ra1, ra2 = pa0 - x0, pa1 - x1, pa2 - x2
            rb0, rb1, rb2 = pb0 - x0, pb1 - x1, pb2 - x2
            count_a, count_b = moving[a], moving[b]
            both = min(count_a, count_b)
            only = max(count_a, count_b)
            between = zip(j0[both:only], j1[both:only], j2[both:only], a0[both:only], a1[both:only], a2[both:only])
            if count_a >= count_b:       # the joints between move a's point only
                own = [-(0.0 + n0 * (e0 + (ay * ra2 - az * ra1)) + n1 * (e1 + (az * ra0 - ax * ra2))
                         + n2 * (e2 + (ax * ra1 - ay * ra0))) for e0, e1, e2, ax, ay, az in between]
            else:                        # ... or b's: minus its column
                own = [-(0.0 + n0 * -(e0 + (ay * rb2 - az * rb1)) + n1 * -(e1 + (az * rb0 - ax * rb2))
                         + n2 * -(e2 + (ax * rb1 - ay * rb0))) for e0, e1, e2, ax, ay, az in between]
            h_m_s = gain * (d - d_s) / margin
            if box is not None:
                w0, w1, w2 = pa0 - pb0, pa1 - pb1, pa2 - pb2
                c0, c1, c2 = w1 * n2 - w2 * n1, w2 * n0 - w0 * n2, w0 * n1 - w1 * n0
                shared_m = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) + SELF_ROW_ROUNDOFF_M
                reach = shared_m * sum(box[:both]) + sum([abs(g) * s for g, s in zip(own, box[both:only])])
                if reach < h_m_s:
                    continue
            row = [-(0.0 + n0 * ((e0 + (ay * ra2 - az * ra1)) - (e0 + (ay * rb2 - az * rb1)))
                     + n1 * ((e1 + (az * ra0 - ax * ra2)) - (e1 + (az * rb0 - ax * rb2)))
                     + n2 * ((e2 + (ax * ra1 - ay * ra0)) - (e2 + (ax * rb1 - ay * rb0))))
                   for e0, e1, e2, ax, ay, az in zip(j0[:both], j1[:both], j2[:both], a0[:both], a1[:both], a2[:both])]
            row += own
            row += [-0.0] * (n_joints - only)
            rows.add_float_row(row, h_m_s)
