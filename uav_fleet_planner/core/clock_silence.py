"""When a node on simulated time should say that it hears no clock: after it has been spinning,
free to take a clock message, for the stated time without one; not while it was busy (a first
plan computed in its start-up or a long callback holds its executor and its clock messages wait)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class ClockSilence:
    """Counts a node's spinning seconds without a clock; :meth:`tick` is called every ``period_s``
    (wall) by a timer of the node's executor. A gap between two ticks longer than a period was
    spent blocked in a callback, not waiting for a clock, and counts as one period."""

    wait_s: float
    period_s: float
    spun_s: float = field(default=0.0, init=False)
    over: bool = field(default=False, init=False)  # a clock was heard, or the warning was given
    _last_s: float | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.wait_s) and self.wait_s > 0):
            raise ValueError(f"wait_s: must be > 0, not {self.wait_s!r}")
        if not (math.isfinite(self.period_s) and 0 < self.period_s <= self.wait_s):
            raise ValueError(f"period_s: must be in (0, wait_s], not {self.period_s!r}")

    def tick(self, now_s: float, clock_heard: bool) -> bool:
        """One tick at wall time ``now_s``; True once: at the tick that completes ``wait_s`` of
        spinning with no clock heard. After a clock is heard it never warns."""
        if self.over:
            return False
        if clock_heard:
            self.over = True
            return False
        if self._last_s is not None:
            self.spun_s += min(max(now_s - self._last_s, 0.0), self.period_s)
        self._last_s = now_s
        self.over = self.spun_s >= self.wait_s - 1e-9
        return self.over
