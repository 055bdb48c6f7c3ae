"""One trial of an experiment as plain data, and the hash that keys it in a results store."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Any

from ..trial import MAX_TIME_S, TrialConfig


@dataclass(frozen=True)
class TrialSpec:
    """Everything that determines one trial: the scenario (suite, seed) and the TrialConfig."""

    suite: str
    seed: int
    planner: str
    controller: str
    sim: str
    noise: float = 0.0
    planner_params: dict[str, Any] = field(default_factory=dict)
    controller_params: dict[str, Any] = field(default_factory=dict)
    max_time: float = MAX_TIME_S

    def canonical_json(self) -> str:
        """Sorted-key JSON of the whole spec; the point sim has no controller."""
        data = asdict(self)
        if self.sim == "point":
            data["controller"], data["controller_params"] = None, {}
        return json.dumps(data, sort_keys=True, separators=(",", ":"))

    @property
    def key(self) -> str:
        """SHA-256 of the canonical JSON: equal configurations share a key, any change makes a new one."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    def trial_config(self) -> TrialConfig:
        return TrialConfig(planner=self.planner, controller=self.controller, sim=self.sim,
                           planner_params=dict(self.planner_params),
                           controller_params=dict(self.controller_params),
                           noise=self.noise, max_time=self.max_time)
