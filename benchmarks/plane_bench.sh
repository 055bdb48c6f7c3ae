#!/usr/bin/env bash
# The 2-D tables of docs/results/plane.md: 50 seeds of each 2-D suite, every planner with the
# ideal point, boundary-following and bug2 with the Husky in PyBullet. 2-D paths round a U are
# long (up to ~40 s at the wheeled robots' 0.5 m/s), so the time limit is 90 s.
# Usage: benchmarks/plane_bench.sh OUT_DIR [WORKERS]
set -euo pipefail
out=${1:?usage: plane_bench.sh OUT_DIR [WORKERS]}
workers=${2:-2}
for suite in seed-2d clutter-2d concave-2d; do
  armbug bench --suite "$suite" --trials 50 --planners go-to-goal,potential-field,boundary-following,bug2 \
    --sim point --max-time 90 --workers "$workers" --quiet --out "$out/point-$suite"
  armbug bench --suite "$suite" --trials 50 --planners boundary-following,bug2 \
    --sim dynamic --max-time 90 --workers "$workers" --quiet --out "$out/husky-$suite"
done
