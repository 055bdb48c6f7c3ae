"""examples/mujoco_loop.py: the Avoider drives a MuJoCo iiwa round the seed obstacle, and
MuJoCo's own distance queries (not armbug's) find the links clear."""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

from script_loader import load_script  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "mujoco_loop.py"
ARM_CLEARANCE_M = 0.1
LINK_CLEARANCE_FLOOR_M = 0.09
"""MuJoCo's mesh distances may sit below the capsules' 0.1 m only by this much."""


def _example() -> ModuleType:
    return load_script(EXAMPLE, "mujoco_loop")


@pytest.mark.slow
@pytest.mark.parametrize("seed", [4, 13])
def test_reaches_with_the_links_clear_in_mujoco(seed: int) -> None:
    result = _example().run(seed, "boundary-following", "qp", 10.0)
    assert result["status"] == "reached"
    assert result["min_link_clearance"] >= LINK_CLEARANCE_FLOOR_M
    assert result["min_ee_clearance"] >= 0.2 - 0.005            # d_min, within the QP's hard margin
    assert 0 < result["steps"] < 10.0 * 240 and result["step_us"] > 0


def test_bad_seed_is_one_line_and_exit_2(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    module = _example()
    monkeypatch.setattr(sys, "argv", ["mujoco_loop.py", "--seed", "-1"])
    assert module.main() == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and "seed" in captured.err
    monkeypatch.setattr(sys, "argv", ["mujoco_loop.py", "--seed", "0", "--planner", "nope"])
    assert module.main() == 2
    assert "planner" in capsys.readouterr().err
