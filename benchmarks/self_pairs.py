"""Which non-adjacent link pairs of an arm can meet inside its joint limits: the `self_pairs` of
its data file (src/armbug/core/robot_data/NAME.toml), the QP's self-clearance rows.

    python benchmarks/self_pairs.py --robot panda [--samples N] [--seed S] [--json]
    python benchmarks/self_pairs.py --urdf PATH --ee-link NAME [--speed-limit RAD_S]

Every non-adjacent pair is sampled over the joints between its links on PyBullet's meshes and
refined by a local search (armbug.robots.self_pairs); a pair is kept when the smallest distance
found is below the arm's self clearance + the QP's self-influence margin + PAIR_SAFETY_M. Prints
each pair's smallest distance and the TOML line to paste.
"""

from __future__ import annotations

import argparse
import json

from armbug.control.qp import SELF_INFLUENCE_M
from armbug.core.robot_spec import robot_spec
from armbug.robots.self_pairs import PAIR_SAFETY_M, PAIR_SAMPLES, PAIR_SEED, pair_reaches, pairs_that_meet


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="iiwa")
    parser.add_argument("--urdf", default="")
    parser.add_argument("--ee-link", default="")
    parser.add_argument("--speed-limit", type=float, default=0.0)
    parser.add_argument("--samples", type=int, default=PAIR_SAMPLES)
    parser.add_argument("--seed", type=int, default=PAIR_SEED)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    spec = robot_spec(args.robot, args.urdf, args.ee_link, args.speed_limit)
    reach_m = spec.self_clearance_m + SELF_INFLUENCE_M + PAIR_SAFETY_M
    reaches = pair_reaches(spec, args.samples, args.seed)
    kept = pairs_that_meet(reaches, reach_m)

    def name(k: int) -> str:
        return spec.root_link if k < 0 else spec.link_names[k]

    rows = [{"a": name(r.a), "b": name(r.b), "joints": list(r.joints), "nearest_m": round(r.nearest_m, 4),
             "kept": (r.a, r.b) in kept} for r in reaches]
    if args.json:
        print(json.dumps({"robot": spec.name, "reach_m": reach_m, "samples": args.samples, "seed": args.seed,
                          "pairs": rows}))
        return
    print(f"{spec.name}: {len(reaches)} non-adjacent pairs, {len(kept)} within {reach_m:.3f} m "
          f"({args.samples} samples per pair, seed {args.seed})")
    for row in rows:
        print(f"  {row['a']:>20} {row['b']:>20}  joints {row['joints']}  nearest {row['nearest_m']:+.4f} m"
              f"  {'kept' if row['kept'] else 'pruned'}")
    names = [[name(a), name(b)] for a, b in kept]
    print("self_pairs = " + json.dumps(names))


if __name__ == "__main__":
    main()
