"""What the arm is wedged in when arm-aware falls back, and whether any EE line gets it out.

    python benchmarks/wedge_probe.py --suite clutter --seed 4 [--arm-clearance 0.05]

Runs the trial (arm-aware/qp, as `armbug run`) to the supervisor's first fallback call and
there prints: each joint's margin to its position limits [rad], the arm's clearance margin
[m] (mesh), the target's position IK on the arm's own branch (its margin [m]) and the joint
distance to the clear target configuration [rad]; then tries EE polylines from the stall to
the goal through one via point (DIRECTIONS x OFFSETS_M, at the stall or the line's middle),
kept only where the EE keeps d_min + 5 mm, each followed by supervisors/ee_line.py with the
null space drawn towards the clear target configuration or one of the supervisor's random IK
branches at NULL_GAINS, and prints how many candidates were tried, how many held, and the
shortest that held (EE path / straight from the stall).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from armbug.core.scenario import make_scenario
from armbug.robots.ik import position_ik_near
from armbug.supervisors import arm_aware, ee_line
from armbug.trial import run_trial

OFFSETS_M = (0.1, 0.2, 0.3)
DIRECTIONS = ((0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))
NULL_GAINS = (0.05, 0.15, 0.3)


class Probed(Exception):
    """Ends the trial after the probe."""


def _probe(self: arm_aware.ArmAwareSupervisor, q: np.ndarray) -> None:
    checker, spec = self.checker, self.checker.sim.spec
    x, goal = self._ee_position(q), self.planner.goal_world
    limits = np.minimum(q - spec.joint_lower_rad, spec.joint_upper_rad - q)
    print(f"stall at {self.time_s:.2f} s, EE {np.linalg.norm(goal - x):.3f} m from the goal")
    print("joint-limit margins [rad]:", np.round(limits, 3).tolist())
    print(f"arm clearance margin: {checker.margin_m(q, 0.05):.4f} m")
    own = position_ik_near(checker.sim, goal, q)
    if own is not None:
        print(f"own-branch IK of the target: margin {checker.margin_m(own, 0.05):.4f} m, valid {checker.valid(own)}")
    print(f"joint distance to the clear target configuration: {np.linalg.norm(q - self.q_target_rad):.2f} rad")
    checker.relax_for(q)
    valid = arm_aware.relaxed_validity(checker, [q, self.q_target_rad])
    resolution = arm_aware.STATE_RESOLUTION * float(np.linalg.norm(spec.joint_upper_rad - spec.joint_lower_rad))
    pool, _ = self._random_goal_pool(time.perf_counter())
    targets = [self.q_target_rad, *pool]
    line = goal - x
    tried, held = 0, []
    for gain in NULL_GAINS:
        ee_line.NULL_GAIN = gain
        for q_null in targets:
            for offset in OFFSETS_M:
                for direction in DIRECTIONS:
                    for along in (0.0, 0.5):
                        polyline = np.array([x, x + along * line + offset * np.array(direction, float), goal])
                        if not all(o.segment_clearance_m(a, b) >= checker.d_min_m + ee_line.EE_LINE_MARGIN_M
                                   for a, b in zip(polyline[:-1], polyline[1:]) for o in checker.obstacles):
                            continue
                        tried += 1
                        if ee_line.follow_polyline(q, polyline, q_null, valid, checker.hulls.ee_point_and_jacobian,
                                                   resolution, spec.joint_lower_rad, spec.joint_upper_rad) is not None:
                            held.append(float(np.sum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))
                                              / np.linalg.norm(line)))
    print(f"EE via-point candidates: {tried} tried ({len(targets)} null-space targets x {len(NULL_GAINS)} gains), "
          f"{len(held)} held" + (f", shortest {min(held):.2f} x the straight line" if held else ""))
    raise Probed


def main() -> None:
    """Run to the first fallback and probe there."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--suite", default="clutter")
    p.add_argument("--seed", type=int, default=4)
    p.add_argument("--arm-clearance", type=float, default=0.05)
    args = p.parse_args()
    arm_aware.ArmAwareSupervisor._fallback = _probe  # type: ignore[method-assign]
    try:
        run_trial(make_scenario(args.suite, args.seed), planner="arm-aware", controller="qp",
                  controller_params={"arm_clearance": args.arm_clearance}, seed=args.seed)
        print("no fallback")
    except Probed:
        pass


if __name__ == "__main__":
    main()
