"""The one copy of the loop's stopping rules (avoider.rules.StopRules), used by the Avoider and the trial."""

from __future__ import annotations

import math

from armbug.avoider import StopRules
from armbug.core.config import DEADLOCK_SPEED_M_S, GOAL_TOLERANCE_M


class _Planner:
    gave_up: str | None = None


class _Supervisor:
    def __init__(self, status: str | None) -> None:
        self.status = status


def test_deadlock_after_the_deadlock_time_of_slow_steps() -> None:
    """An EE creeping at 0.9x the deadlock speed is a deadlock at the first check after
    deadlock_time of slow steps (counted here independently), never before; one fast step resets it."""
    dt, deadlock_time = 0.01, 0.5
    rules, planner = StopRules([1.0, 0.0, 0.0], dt, deadlock_time), _Planner()
    step_m = 0.9 * DEADLOCK_SPEED_M_S * dt
    x = [0.0, 0.0, 0.0]
    assert rules.check(x, planner) is None
    x = [0.05, 0.0, 0.0]                                 # a fast step first
    assert rules.check(x, planner) is None
    slow_checks = math.floor(deadlock_time / dt) + 1     # the slow time must exceed deadlock_time
    statuses = []
    for _ in range(slow_checks + 5):
        x = [x[0] + step_m, 0.0, 0.0]
        statuses.append(rules.check(x, planner))
        if statuses[-1] is not None:
            break
    assert statuses[-1] == "deadlock"
    assert abs(len(statuses) - slow_checks) <= 1           # the float sum of dt may land either side
    assert all(s is None for s in statuses[:-1])


def test_order_and_names_of_the_rules() -> None:
    """reached beats everything; then collision, the planner's reason (or the caller's name for
    it), stopped_safe, a supervisor's status (which replaces the deadlock rule)."""
    target = [0.3, 0.2, 0.5]
    near = [target[0] + 0.5 * GOAL_TOLERANCE_M, target[1], target[2]]
    far = [0.0, 0.0, 0.0]
    gave_up = _Planner()
    gave_up.gave_up = "loop"
    assert StopRules(target, 0.01).check(near, gave_up, outrun=True, touching=True) == "reached"
    assert StopRules(target, 0.01).check(near, _Planner(), orientation_reached=lambda: False) is None
    assert StopRules(target, 0.01).check(far, gave_up, outrun=True, touching=True) == "collision"
    assert StopRules(target, 0.01).check(far, gave_up, outrun=True) == "loop"
    assert StopRules(target, 0.01, gave_up_status="stalled").check(far, gave_up) == "stalled"
    assert StopRules(target, 0.01).check(far, _Planner(), outrun=True) == "stopped_safe"
    supervised = StopRules(target, 0.01, deadlock_time_s=0.0)
    for _ in range(5):                                     # standing still: no deadlock while supervised
        assert supervised.check(far, _Planner(), supervisor=_Supervisor(None)) is None
    assert supervised.check(far, _Planner(), supervisor=_Supervisor("no_path")) == "no_path"
