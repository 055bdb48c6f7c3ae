"""The write-up's experiment (`armbug bench`, defaults) gives the committed reference table.

`tests/data/bench_reference.csv` was written by `armbug bench --out DIR` before the layered
refactor (wall times dropped). A refactor must not change a status or a metric: statuses and
integers exactly, floats to 1e-9 relative (the trials are deterministic; the tolerance only
absorbs the CSV's decimal round trip).

The test runs the first SEED_TRIALS seed and WIDE_TRIALS wide trials of every planner (54 of the
table's 180: a change to a planner, the controller or the simulation moves many of them) to keep
the suite within its 3-minute budget; `ARMBUG_FULL_REGRESSION=1` runs and compares all 180.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

REFERENCE_CSV = Path(__file__).parent / "data" / "bench_reference.csv"
FLOAT_RTOL = 1e-9
REFERENCE_SEED_TRIALS, REFERENCE_WIDE_TRIALS = 50, 10
"""The reference table's trials per planner (`armbug bench`'s defaults)."""
FULL = os.environ.get("ARMBUG_FULL_REGRESSION") == "1"
SEED_TRIALS, WIDE_TRIALS = (REFERENCE_SEED_TRIALS, REFERENCE_WIDE_TRIALS) if FULL else (15, 3)


def _key(row: dict[str, str]) -> tuple[str, str, str]:
    return row["planner"], row["suite"], row["seed"]


def _same(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        fa, fb = float(a), float(b)
    except ValueError:
        return False
    return math.isclose(fa, fb, rel_tol=FLOAT_RTOL, abs_tol=1e-12)


@pytest.mark.slow
def test_bench_matches_committed_reference(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    proc = subprocess.run([sys.executable, "-m", "armbug.cli", "bench", "--out", str(out),
                           "--trials", str(SEED_TRIALS), "--wide", str(WIDE_TRIALS)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    with REFERENCE_CSV.open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 3 * (REFERENCE_SEED_TRIALS + REFERENCE_WIDE_TRIALS)
    first = {"seed": SEED_TRIALS, "wide": WIDE_TRIALS}
    reference = {_key(r): r for r in table if int(r["seed"]) < first[r["suite"]]}
    with (out / "results.csv").open() as fh:
        got = {_key(r): r for r in csv.DictReader(fh)}
    assert len(reference) == 3 * (SEED_TRIALS + WIDE_TRIALS)
    assert set(got) == set(reference)
    mismatches = [(key, col, ref[col], got[key].get(col))
                  for key, ref in reference.items() for col in ref
                  if not _same(ref[col], got[key].get(col, "<missing>"))]
    assert not mismatches, mismatches[:10]
