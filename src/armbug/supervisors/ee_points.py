"""The EE points planning asks for, remembered: single configurations and sampled joint segments.

Shortening a plan for the EE's path measures the same joint segments' EE paths again and again
(smoothing.ee_length_m samples every segment at EE_SAMPLE_RAD; the greedy pass re-measures the
polyline between each pair of vertices). `EePoints(hulls)` is the EE position callable the
smoothing takes: `points(q)` is the hull model's EE point (HullArm.ee_position_at: forward
kinematics once per configuration), and `points.segment_points(a, b, step_rad)` the EE points of
smoothing's samples of the segment a -> b (its end left out), computed once per segment: the same
arrays bit for bit, so the same lengths and the same decisions.
"""

from __future__ import annotations

import numpy as np

from ..robots.hull_distances import HullArm
from .smoothing import segment_states

SEGMENT_MEMO_SIZE = 20_000
"""Segments whose EE points are remembered (then the memo starts afresh)."""


class EePoints:
    """See the module docstring: the EE point [m] of q [rad], and of a segment's samples."""

    def __init__(self, hulls: HullArm) -> None:
        self.hulls = hulls
        self._segments: dict[tuple[bytes, bytes, float], np.ndarray] = {}

    def __call__(self, q_rad: np.ndarray) -> np.ndarray:
        """The EE point [m] (3,) at q [rad] (n,) (read-only)."""
        return self.hulls.ee_position_at(q_rad)

    def segment_points(self, a_rad: np.ndarray, b_rad: np.ndarray, step_rad: float) -> np.ndarray:
        """The EE points [m] (k, 3) of `segment_states(a, b, step_rad)` less its last state (read-only)."""
        key = (np.asarray(a_rad, dtype=float).tobytes(), np.asarray(b_rad, dtype=float).tobytes(), float(step_rad))
        out = self._segments.get(key)
        if out is None:
            if len(self._segments) >= SEGMENT_MEMO_SIZE:
                self._segments.clear()
            out = np.array([self(q) for q in segment_states(a_rad, b_rad, step_rad)[:-1]])
            out.flags.writeable = False
            self._segments[key] = out
        return out
