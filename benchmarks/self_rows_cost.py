"""What the QP's self-clearance rows cost: the same trials with `self_collision` on and off.

    python benchmarks/self_rows_cost.py [--robots iiwa,panda,xarm6] [--seeds 4] [--sim kinematic]
                                        [--planner go-to-goal] [--max-time 8] [--json]

Each trial (`clutter` seeds 0..N-1 in each arm's workspace, the QP at arm clearance 0.05 m) runs
with the rows off, then on, one after the other in this process; the figure is the ratio of the
process CPU time summed over all trials (on / off), so a drift of the machine's load falls on
both sides. Also prints each pair's status and min_self_clearance.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from armbug.core.robot_spec import named_robot
from armbug.core.scenario import make_scenario
from armbug.trial import run_trial

ARM_CLEARANCE_M = 0.05


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="iiwa,panda,xarm6")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--sim", default="kinematic", choices=["kinematic", "dynamic"])
    parser.add_argument("--planner", default="go-to-goal")
    parser.add_argument("--max-time", type=float, default=8.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    cpu_s = {False: 0.0, True: 0.0}
    trials = []
    for robot in args.robots.split(","):
        spec = named_robot(robot)
        for seed in range(args.seeds):
            scenario = make_scenario("clutter", seed, spec)
            row: dict[str, object] = {"robot": robot, "seed": seed}
            for on in (False, True):
                start = time.process_time()
                result = run_trial(scenario, planner=args.planner, controller="qp", sim=args.sim, robot=robot,
                                   controller_params={"arm_clearance": ARM_CLEARANCE_M, "self_collision": on},
                                   max_time=args.max_time)
                cpu_s[on] += time.process_time() - start
                key = "on" if on else "off"
                row[key] = {"status": result.status, "min_self_clearance": result.metrics["min_self_clearance"]}
            trials.append(row)
            if not args.json:
                print(json.dumps(row))
    out = {"cpu_ratio_on_off": cpu_s[True] / cpu_s[False], "cpu_s_on": cpu_s[True], "cpu_s_off": cpu_s[False],
           "sim": args.sim, "planner": args.planner, "trials": len(trials),
           "loadavg_1min": [load_before, os.getloadavg()[0]]}
    if args.json:
        out["per_trial"] = trials
    print(json.dumps(out))


if __name__ == "__main__":
    main()
