"""The layers of the design hold at run time: the pure core and the planners load no
simulation or plotting library (the import-linter contracts in pyproject.toml check the
static imports; this checks what a fresh interpreter actually loads)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("pybullet", "pybullet_data", "matplotlib", "imageio", "PIL", "plotly", "qpsolvers", "pinocchio")


def _loaded_after(code: str) -> list[str]:
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    return list(json.loads(proc.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("code", [
    "import armbug",
    "import armbug, armbug.planners",
    "import armbug; armbug.seed_scenario(0); armbug.wide_scenario(3)",
    "import armbug.core.scenario, armbug.core.metrics, armbug.core.records, armbug.core.config",
    "from armbug.planners import make_planner; import armbug; s = armbug.seed_scenario(0); "
    "p = make_planner('boundary-following', s.target, s.d_min); p.plan(s.start, s.obstacles)",
])
def test_core_and_planners_load_no_heavy_library(code: str) -> None:
    assert _loaded_after(code) == []


def test_the_probe_sees_a_heavy_import() -> None:
    """The probe itself can fail: the trial runner does load PyBullet."""
    assert "pybullet" in _loaded_after("import armbug; armbug.run_trial")
