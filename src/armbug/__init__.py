"""armbug: reactive obstacle avoidance for a simulated 7-DOF KUKA LBR iiwa."""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import ArmbugError, InputError, UnreachableError  # noqa: E402
from .scenario import Scenario, make_scenario, seed_scenario, wide_scenario  # noqa: E402
from .trial import TrialConfig, TrialResult, run_trial  # noqa: E402

__all__ = ["ArmbugError", "InputError", "Scenario", "TrialConfig", "TrialResult", "UnreachableError",
           "__version__", "make_scenario", "run_trial", "seed_scenario", "wide_scenario"]
