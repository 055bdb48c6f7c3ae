"""armbug: reactive obstacle avoidance for a simulated 7-DOF KUKA LBR iiwa.

`import armbug` loads the pure core only (numpy): `armbug.seed_scenario(0)` needs neither
PyBullet nor matplotlib. `run_trial`, `TrialConfig` and `TrialResult` load the simulation
layer on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .core.errors import ArmbugError, InputError, UnreachableError
from .core.scenario import Scenario, make_scenario, seed_scenario, wide_scenario
from .core.version import __version__

if TYPE_CHECKING:
    from .trial import TrialConfig, TrialResult, run_trial

_FROM_TRIAL = ("TrialConfig", "TrialResult", "run_trial")


def __getattr__(name: str) -> Any:
    """The trial runner's names, imported on first use (they load PyBullet)."""
    if name in _FROM_TRIAL:
        from . import trial

        return getattr(trial, name)
    raise AttributeError(f"module 'armbug' has no attribute {name!r}")


__all__ = ["ArmbugError", "InputError", "Scenario", "TrialConfig", "TrialResult", "UnreachableError",
           "__version__", "make_scenario", "run_trial", "seed_scenario", "wide_scenario"]
