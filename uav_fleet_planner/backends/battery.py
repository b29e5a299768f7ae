"""Endurance left on a real vehicle's battery, in seconds, from what its autopilot reports.

An autopilot reports the pack's remaining percentage (SYS_STATUS / BATTERY_STATUS
``battery_remaining``), not seconds. Seconds left = percentage / drain rate. Until the drain
has been seen, the rate is that of the stated full-pack endurance ``capacity_s`` (the
``battery_capacity_s`` parameter, by default the scenario's ``endurance_s``). Once the vehicle
has cruised or hovered for ``min_span_s`` of its own time (``time_boot_ms``, so a SITL
``--speedup`` counts in vehicle seconds), the rate is the least-squares slope of the
percentage over the last ``window_s``. Take-off is left out: the climb drains several times
faster (ArduCopter SITL: ~5 % for 20 m) and would make the estimate pessimistic.
"""

from __future__ import annotations

from collections import deque


class BatteryEstimate:
    """Seconds of flight left from ``(vehicle time, remaining %)`` samples."""

    def __init__(self, capacity_s: float, window_s: float = 120.0, min_span_s: float = 60.0):
        if not capacity_s > 0:
            raise ValueError(f"battery capacity must be > 0 s, not {capacity_s}")
        self.capacity_s, self.window_s, self.min_span_s = capacity_s, window_s, min_span_s
        self._samples: deque[tuple[float, float]] = deque()

    def add(self, vehicle_s: float, pct: float) -> None:
        """A reading taken in cruise or hover (not during take-off or on the ground)."""
        if self._samples and vehicle_s <= self._samples[-1][0]:
            return
        self._samples.append((vehicle_s, pct))
        while self._samples and self._samples[0][0] < vehicle_s - self.window_s:
            self._samples.popleft()

    def drain_pct_per_s(self) -> float | None:
        """The observed drain (% per vehicle second), or None while too little was seen."""
        if len(self._samples) < 3 or self._samples[-1][0] - self._samples[0][0] < self.min_span_s:
            return None
        n = len(self._samples)
        mt = sum(t for t, _ in self._samples) / n
        mp = sum(p for _, p in self._samples) / n
        var = sum((t - mt) ** 2 for t, _ in self._samples)
        slope = sum((t - mt) * (p - mp) for t, p in self._samples) / var
        return -slope if slope < 0 else None

    def seconds_left(self, pct: float) -> float:
        """Endurance left at ``pct`` % remaining."""
        rate = self.drain_pct_per_s()
        return max(0.0, pct) / rate if rate else max(0.0, pct) / 100.0 * self.capacity_s
