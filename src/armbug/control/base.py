"""Controller interface: desired EE velocity [m/s] in, joint velocities [rad/s] out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..core.proximity import LinkProximity, pair_table_arrays

ProximityArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""Link-obstacle closest pairs as arrays: link indices (m,) int (-1 the base), obstacle
indices (m,) int, surface distances (m,) [m], points on the links (m, 3) and on the
obstacles (m, 3) [m], world frame."""
PairRow = tuple[float, ...]
"""One link-obstacle closest pair as floats: link index (-1 the base), obstacle index, surface
distance [m], point on the link (3) and on the obstacle (3) [m], world frame."""


@dataclass(slots=True)
class ControlInput:
    """What a controller sees each step (world frame). Slotted, with immutable defaults: built
    every control step (0.27 us instead of 0.56)."""

    q_rad: np.ndarray              # (7,)
    ee_jacobian: np.ndarray        # (3, 7) linear Jacobian of the EE point
    v_des_world: np.ndarray        # (3,) desired EE velocity [m/s]
    timestep_s: float
    proximities: Sequence[LinkProximity] = ()  # filled if needs_proximity
    point_jacobians: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    """(link indices (m,), points (m, 3) [m] in world) -> (m, 3, 7) linear Jacobians of those
    points, each fixed to its link."""
    obstacle_velocities: Sequence[np.ndarray] = ()  # (3,) each [m/s]
    ee_clearances: Sequence[tuple[float, Sequence[float]]] = ()
    """Per obstacle: the EE point's surface distance [m] and unit outward normal (3,) (floats
    or an array)."""
    d_min: float | None = None     # the EE clearance the task asks for [m]
    proximity_batch: ProximityArrays | None = None
    """The same pairs as `proximities`, as arrays (either may be given)."""
    ee_angular_jacobian: np.ndarray | None = None
    """(3, 7) angular Jacobian of the EE link: its columns are the joint axes in world."""
    ee_position_world: np.ndarray | None = None
    """(3,) the EE point [m]; with ee_angular_jacobian it gives any link point's Jacobian."""
    proximity_rows: list[PairRow] | None = None
    """The same pairs as rows of floats (the fastest path: no arrays to build and unpack)."""
    qd_ref_rad_s: np.ndarray | None = None
    """(n,) a joint-velocity reference [rad/s] (a supervisor's tracked plan) that a controller
    with `tracks_joint_reference` follows in joint space (v_des is then J qd_ref)."""
    orientation_error_world: np.ndarray | None = None
    """(3,) rotation vector [rad] from the EE's orientation to the target's (world frame; None:
    the orientation is free). A controller that supports pose targets turns it into a secondary task."""
    ee_jacobian_6: np.ndarray | None = None
    """(6, 7) [ee_jacobian; ee_angular_jacobian] in one C-contiguous array, when the caller has
    them so (a controller then needs no copy to stack them)."""
    self_rows: list[tuple[float, ...]] | None = None
    """Non-adjacent link pairs nearer than the controller's `self_radius_m`: (link a, link b,
    distance [m], point on a (3), point on b (3) [m], and optionally the unit normal from b to a (3)), world frame."""
    swept_rows: list[PairRow] | None = None
    """Each link capsule's closest pair with each moving ball's swept capsule over the controller's
    `swept_horizon_s` (control.swept.swept_pair_rows), nearer than its `proximity_radius_m`: rows as
    `proximity_rows`, the point on the obstacle side on the corridor, the second column an index into
    `swept_velocities` (None: none asked)."""
    swept_velocities: Sequence[np.ndarray] = ()
    """(3,) each [m/s]: how fast the corridor of each swept row moves where it is nearest."""

    def proximity_arrays(self) -> ProximityArrays | None:
        """`proximity_rows`, `proximity_batch` or `proximities` as arrays; None when there are
        no pairs."""
        if self.proximity_rows is not None:
            return pair_table_arrays(self.proximity_rows) if self.proximity_rows else None
        if self.proximity_batch is not None:
            return self.proximity_batch if self.proximity_batch[0].size else None
        if not self.proximities:
            return None
        pairs = self.proximities
        return (np.array([p.link_index for p in pairs]), np.array([p.obstacle_index for p in pairs]),
                np.array([p.distance_m for p in pairs]),
                np.array([p.point_on_link_world for p in pairs]),
                np.array([p.point_on_obstacle_world for p in pairs]))

    def pair_rows(self) -> list[PairRow]:
        """`proximity_rows`, else the pairs of `proximity_arrays` as rows (empty: no pairs)."""
        if self.proximity_rows is not None:
            return self.proximity_rows
        arrays = self.proximity_arrays()
        if arrays is None:
            return []
        links, obstacles, distance, on_link, on_obstacle = arrays
        rows: list[PairRow] = np.column_stack((links, obstacles, distance, on_link, on_obstacle)).tolist()
        return rows


@dataclass(slots=True)
class ControlOutput:
    """Joint velocity command and what the controller had to do to produce it."""

    qd_rad_s: np.ndarray           # (7,)
    speed_scale: float = 1.0       # < 1 when joint speed limits scaled the command down
    safe_stop: bool = False        # True when the controller found no admissible motion
    reason: str = ""
    slack: float = 0.0             # QP: clearance slack used [m/s]
    outrun: bool = False           # the safe stop is an outrun: an obstacle closes in faster than the arm can leave


@dataclass
class ControllerCounters:
    """What a controller did over a trial: per-step solve times [s] (empty when it solves no
    optimisation), safe stops, and the largest clearance slack used [m/s]."""

    solve_times_s: list[float] = field(default_factory=list)
    record_solve_times: bool = True
    """False: `solve_times_s` stays empty (a caller's endless control loop, where the list would grow
    by one float per step for ever)."""
    safe_stops: int = 0
    max_slack_m_s: float = 0.0
    evasions: int = 0
    """QP steps solved with the evading slack (a moving obstacle made the rows infeasible)."""


class Controller(ABC):
    """Maps a desired end-effector velocity to joint velocities, within the joint limits."""

    name: ClassVar[str]
    needs_proximity: ClassVar[bool] = False
    tracks_joint_reference: ClassVar[bool] = False
    """True when `compute` follows ControlInput.qd_ref_rad_s (the QP: a joint-space task under
    the same clearance rows); else a supervisor's reference is sent as the command."""

    def __init__(self) -> None:
        self.counters = ControllerCounters()
        """Typed counters, updated by `compute`."""

    @property
    def solve_times_s(self) -> list[float]:
        """Wall-clock time of each step's optimisation [s] (empty: the controller solves none)."""
        return self.counters.solve_times_s

    @property
    def safe_stops(self) -> int:
        """How many steps ended in a safe stop (qd = 0)."""
        return self.counters.safe_stops

    def proximity_model(self) -> str:
        """Which link geometry the proximities should come from: "mesh" (PyBullet's link
        meshes) or "capsules" (the conservative capsule model: cheaper, never farther)."""
        return "mesh"

    def capsule_backend(self) -> str:
        """Who should compute the capsule model's distances (core.proximity.CAPSULE_BACKENDS)."""
        return "auto"

    def proximity_radius_m(self) -> float:
        """Link-obstacle pairs nearer than this [m] must be in ControlInput.proximities."""
        return 0.0

    def supports_orientation(self) -> bool:
        """Whether it takes ControlInput.orientation_error_world (a pose target)."""
        return False

    def self_radius_m(self) -> float:
        """Non-adjacent link pairs nearer than this [m] must be in ControlInput.self_rows (0: none)."""
        return 0.0

    def ee_link_clearance_m(self, d_min_m: float | None) -> float | None:
        """The clearance [m] the end-effector link keeps at this d_min (None: not constrained)."""
        return None

    def swept_horizon_s(self) -> float:
        """How far ahead [s] the moving balls' corridors should be swept into ControlInput.swept_rows
        (0: the controller takes none)."""
        return 0.0

    def start_clearance_m(self) -> float | None:
        """Arm clearance [m] the start configuration should have (None: any IK answer)."""
        return None

    @abstractmethod
    def compute(self, inp: ControlInput) -> ControlOutput:
        """The joint velocity command for this step."""
