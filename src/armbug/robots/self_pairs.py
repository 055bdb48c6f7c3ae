"""Which non-adjacent link pairs of an arm can meet inside its joint limits (the QP's self rows).

A pair's distance depends only on the joints between its two links. Each pair is sampled over
those joints (uniform inside the spec's position limits, the others at the home posture) on
PyBullet's meshes, then the PAIR_REFINE_STARTS nearest samples are each refined by a local
search (shrinking random steps inside the limits). A pair whose smallest distance found stays
beyond `reach_m` is left out of the QP's self-clearance rows. This is a sampled analysis, not a
proof; `reach_m` is the rows' influence radius plus a safety buffer (PAIR_SAFETY_M), and
tests/test_self_pairs.py re-samples the pruned pairs with another seed.

`benchmarks/self_pairs.py --robot NAME` prints the `self_pairs` line of a data file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.robot_spec import RobotSpec
from .iiwa import ArmSimulation

PAIR_SAMPLES = 1500
"""Random configurations per pair."""
PAIR_REFINE_STARTS = 3
"""The nearest samples each refined by the local search."""
PAIR_REFINE_STEPS = 120
"""Local-search steps per start."""
PAIR_REFINE_STEP_RAD = 0.3
"""The local search's first step size [rad]; it halves after every PAIR_REFINE_PATIENCE misses."""
PAIR_REFINE_PATIENCE = 10
PAIR_QUERY_M = 0.3
"""Pairs farther apart than this [m] count as this far."""
PAIR_SAFETY_M = 0.03
"""Buffer [m] beyond the rows' radius below which a pair is kept (the sampling's margin)."""
PAIR_SEED = 0


@dataclass(frozen=True)
class PairReach:
    """A link pair (PyBullet indices), the joints that move one against the other (0-based
    controlled joints), and the smallest mesh distance found [m] with its configuration."""

    a: int
    b: int
    joints: tuple[int, ...]
    nearest_m: float
    q_rad: np.ndarray


def pair_joints(spec: RobotSpec, a: int, b: int) -> tuple[int, ...]:
    """The controlled joints (0-based) between links a and b (-1: the root)."""
    counts = {-1: 0, **dict(enumerate(spec.link_joint_count))}
    low, high = sorted((counts[a], counts[b]))
    return tuple(range(low, high))


def _distance_m(sim: ArmSimulation, a: int, b: int, q_rad: np.ndarray) -> float:
    sim.reset(q_rad)
    found = sim.pair_closest_points(a, b, PAIR_QUERY_M)
    return min([PAIR_QUERY_M, *[c[8] for c in found]])


def pair_reaches(spec: RobotSpec, samples: int = PAIR_SAMPLES, seed: int = PAIR_SEED) -> list[PairReach]:
    """Every non-adjacent pair's (RobotSpec.self_link_pairs) smallest mesh distance found inside the
    position limits (the module docstring), in a kinematic PyBullet client of its own."""
    rng = np.random.default_rng(seed)
    sim = ArmSimulation([], mode="kinematic", spec=spec)
    lower, upper = spec.joint_lower_rad, spec.joint_upper_rad
    out = []
    try:
        for a, b in spec.self_link_pairs:
            joints = list(pair_joints(spec, a, b))
            q = np.tile(spec.home_q_rad, (samples, 1))                              # (S, n)
            q[:, joints] = rng.uniform(lower[joints], upper[joints], size=(samples, len(joints)))
            d = np.array([_distance_m(sim, a, b, row) for row in q])
            best_d, best_q = float(d.min()), q[int(d.argmin())].copy()
            for start in np.argsort(d)[:PAIR_REFINE_STARTS]:
                here, here_d, step, misses = q[start].copy(), float(d[start]), PAIR_REFINE_STEP_RAD, 0
                for _ in range(PAIR_REFINE_STEPS):
                    trial = here.copy()
                    trial[joints] = np.clip(here[joints] + rng.normal(0.0, step, len(joints)),
                                            lower[joints], upper[joints])
                    trial_d = _distance_m(sim, a, b, trial)
                    if trial_d < here_d:
                        here, here_d, misses = trial, trial_d, 0
                    else:
                        misses += 1
                        if misses >= PAIR_REFINE_PATIENCE:
                            step, misses = 0.5 * step, 0
                if here_d < best_d:
                    best_d, best_q = here_d, here
            out.append(PairReach(a, b, tuple(joints), best_d, best_q))
    finally:
        sim.close()
    return out


def pairs_that_meet(reaches: list[PairReach], reach_m: float) -> list[tuple[int, int]]:
    """The pairs whose smallest distance found is below `reach_m` [m]."""
    return [(r.a, r.b) for r in reaches if r.nearest_m < reach_m]
