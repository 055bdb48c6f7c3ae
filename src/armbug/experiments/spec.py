"""One trial of an experiment as plain data (declared in core.config; re-exported here)."""

from __future__ import annotations

from ..core.config import TrialConfig, TrialSpec

__all__ = ["TrialConfig", "TrialSpec"]
