"""When and how far ahead a tracked joint-space plan is watched against the moving obstacles.

A plan is checked when it is made against the obstacles of that moment; a moving obstacle may
walk into it afterwards. Every WATCH_PERIOD_S of tracking (and once when the plan is made) the
supervisor checks the timed plan's states over WATCH_HORIZON_S against every obstacle where it
will be then (supervisors.arm_aware `_plan_clear`: the world model's obstacles `at_time`, their
prescribed motion or sensed velocity). A failing state invalidates the plan: the supervisor
hands the arm back to the reactive layer (the QP's velocity-aware clearance rows).
"""

from __future__ import annotations

WATCH_HORIZON_S = 1.5
"""How far ahead [s] a tracked plan is checked: more than an obstacle at the suite's top speed
(0.5 m/s, core.workcell.ESCAPE_BOUND_M_S) needs to cross the arm's clearance zone (2 x 5 cm + a 12 cm ball)."""
WATCH_PERIOD_S = 0.05
"""The plan is checked again every this long [s] while it is tracked."""


class WatchClock:
    """Says when the plan is due for its next check (every WATCH_PERIOD_S of control steps)."""

    def __init__(self, dt_s: float, period_s: float = WATCH_PERIOD_S) -> None:
        self.every = max(1, int(round(period_s / dt_s)))
        self._steps = 0

    def due(self) -> bool:
        """One control step on; True every `every` steps (and on the first)."""
        due = self._steps % self.every == 0
        self._steps += 1
        return due

    def restart(self) -> None:
        """The next call is due (a new plan)."""
        self._steps = 0
