"""The Avoider in a plain numpy loop (q += qd dt) against `armbug run --sim kinematic`.

    python benchmarks/avoider_equivalence.py --suite seed|clutter|... --controller qp|dls
                                             [--planner P] [--seeds 20] [--first 0] [--no-self-rows] [--json]

For each scenario: `run_trial(..., sim="kinematic")` (PyBullet's kinematics, the trial's
stopping rules, the mesh collision check) and the user's loop: `Avoider.reset`, `solve_ik(start)`,
then `step(q, obstacles)` until a status or the trial's step count, the loop moving its
copies of the obstacles on by dt after each step (moving suites such as workcell-moving).
It prints, per seed, both statuses, whether they agree, the path-length difference [mm], and the
Avoider's smallest self-clearance [mm] (its self-row pairs on the link meshes, reported up to
SELF_REPORT_M) beside the trial's (result.json's min_self_clearance, PyBullet's meshes).
The trial's "loop" is the Avoider's
"stalled", a timeout its None. A trial that ends in a collision (a mesh touch, which the
Avoider's capsules do not judge: the caller's simulator does) is compared over its own steps.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from armbug import run_trial
from armbug.avoider import Avoider
from armbug.core.config import MAX_TIME_S
from armbug.core.errors import InputError
from armbug.core.scenario import make_scenario

TRIAL_STATUS_AS_AVOIDER = {"loop": "stalled", "timeout": None, "collision": None}
SELF_REPORT_M = 0.05
"""The Avoider's self-clearance is looked for up to this [m] (farther: reported as this)."""


def compare(suite: str, seed: int, planner: str, controller: str, self_rows: bool = True) -> dict[str, object]:
    """One scenario: both statuses, whether they agree, both path lengths [m]; `self_rows` False runs
    both QPs without their self-clearance rows."""
    scenario = make_scenario(suite, seed)
    params = {} if self_rows or controller != "qp" else {"self_collision": False}
    result = run_trial(scenario, planner=planner, sim="kinematic", controller=controller, seed=seed,
                       controller_params=params)
    av = Avoider(planner=planner, controller=controller, d_min=scenario.d_min, seed=seed,
                 controller_params=dict(params))
    av.reset(scenario.target, scenario.obstacles, np.zeros(av.num_joints))
    q = av.solve_ik(scenario.start)
    steps = len(result.trajectory.t) if result.status == "collision" else int(math.ceil(MAX_TIME_S / av.dt)) + 1
    obstacles = [o.clone() for o in scenario.obstacles]        # moved on as the trial's simulation moves them
    status, length, x_prev, self_m = None, 0.0, None, SELF_REPORT_M
    for _ in range(steps):
        out = av.step(q, obstacles)
        self_m = min([self_m] + [row[2] for row in av.arm.self_rows(SELF_REPORT_M)])
        if x_prev is not None:
            length += float(np.linalg.norm(out.x - x_prev))
        x_prev = out.x
        if out.status is not None:
            status = out.status
            break
        q = q + out.qd * av.dt
        for obstacle in obstacles:
            obstacle.advance(av.dt)
    trial_length = float(result.metrics["path_length"])
    return {"seed": seed, "trial_status": result.status, "avoider_status": status,
            "same_status": TRIAL_STATUS_AS_AVOIDER.get(result.status, result.status) == status,
            "trial_path_m": trial_length, "avoider_path_m": length,
            "path_diff_mm": abs(length - trial_length) * 1000.0,
            "trial_min_self_mm": float(result.metrics.get("min_self_clearance", math.nan)) * 1000.0,
            "avoider_min_self_mm": self_m * 1000.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", default="seed")
    parser.add_argument("--controller", default="qp")
    parser.add_argument("--planner", default="boundary-following")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="one JSON object per seed, then a summary")
    parser.add_argument("--no-self-rows", action="store_true",
                        help="both QPs without their self-clearance rows")
    args = parser.parse_args()
    rows, skipped = [], []
    for seed in range(args.first, args.first + args.seeds):
        try:
            rows.append(compare(args.suite, seed, args.planner, args.controller, not args.no_self_rows))
        except InputError as err:                   # a scenario armbug run refuses (exit 2): not compared
            skipped.append(seed)
            print(f"seed {seed}: skipped, armbug run refuses it ({err})")
    for row in rows:
        print(json.dumps(row) if args.json else
              f"seed {row['seed']}: trial {row['trial_status']}, avoider {row['avoider_status']}, "
              f"same {row['same_status']}, path diff {row['path_diff_mm']:.4f} mm, self clearance "
              f"trial {row['trial_min_self_mm']:.2f} / avoider {row['avoider_min_self_mm']:.2f} mm")
    summary = {"suite": args.suite, "controller": args.controller, "planner": args.planner, "seeds": len(rows),
               "same_status": sum(bool(r["same_status"]) for r in rows),
               "collisions": sum(r["trial_status"] == "collision" for r in rows),
               "max_path_diff_mm": max((float(r["path_diff_mm"]) for r in rows), default=0.0),  # type: ignore[arg-type]
               "avoider_min_self_mm": min((float(r["avoider_min_self_mm"]) for r in rows),  # type: ignore[arg-type]
                                          default=SELF_REPORT_M * 1000.0),
               "skipped_bad_input": skipped}
    print(json.dumps(summary) if args.json else
          f"{summary['same_status']}/{summary['seeds']} same status ({summary['collisions']} trial collisions), "
          f"largest path difference {summary['max_path_diff_mm']:.4f} mm, the Avoider's smallest self clearance "
          f"{summary['avoider_min_self_mm']:.2f} mm; skipped (bad input): {skipped}")


if __name__ == "__main__":
    main()
