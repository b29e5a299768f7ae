"""The vehicle's own time (s since its boot, from ``time_boot_ms``) on the node's clock.

An autopilot stamps its messages with its boot time; the proxy's clock is the mission's (wall
time, or simulated time under ``use_sim_time``). :class:`VehicleClock` pairs each new vehicle
time seen with the node time it was first seen at; a vehicle time maps to the latest pair plus
the difference at the rate observed since the boot (node seconds per vehicle second: a SITL
``--speedup`` or a simulated clock at its own pace), 1 until ``min_span_s`` of vehicle time
have passed. A boot time going backwards is a new boot: the pairs start again.
"""

from __future__ import annotations


class VehicleClock:
    """Maps vehicle times of one boot to node times."""

    def __init__(self, min_span_s: float = 10.0):
        if not min_span_s > 0:
            raise ValueError(f"min_span_s must be > 0, not {min_span_s}")
        self.min_span_s = min_span_s
        self._first: tuple[float, float] | None = None  # (vehicle s, node s) at the boot's first sight
        self._last: tuple[float, float] | None = None  # the latest new vehicle time seen

    def observe(self, vehicle_s: float | None, node_s: float) -> None:
        """The vehicle's latest time is ``vehicle_s`` at node time ``node_s`` (ignored unless new)."""
        if vehicle_s is None or (self._last is not None and vehicle_s == self._last[0]):
            return
        if self._last is not None and vehicle_s < self._last[0]:
            self._first = None  # a new boot
        if self._first is None:
            self._first = (vehicle_s, node_s)
        self._last = (vehicle_s, node_s)

    @property
    def rate(self) -> float:
        """Node seconds per vehicle second since the boot (1 until ``min_span_s`` have passed)."""
        if self._first is None or self._last is None or self._last[0] - self._first[0] < self.min_span_s:
            return 1.0
        return (self._last[1] - self._first[1]) / (self._last[0] - self._first[0])

    def to_node(self, vehicle_s: float) -> float | None:
        """The node time of vehicle time ``vehicle_s`` (None before any vehicle time was seen)."""
        if self._last is None:
            return None
        return self._last[1] + (vehicle_s - self._last[0]) * self.rate
