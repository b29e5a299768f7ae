"""The vehicle backend of one UAV, built from a proxy's options (its parameter values)."""

from __future__ import annotations

from typing import Any, Mapping

from ..core.scenario import Scenario, Uav
from .base import VehicleBackend
from .sim import Faults, sim_vehicle

#: The kinds of backend, as the proxy's ``backend`` parameter names them.
BACKENDS = ("sim", "mavlink")


def make_backend(kind: str, scenario: Scenario, uav: Uav, options: Mapping[str, Any]) -> VehicleBackend:
    """The ``kind`` backend of ``uav`` in ``scenario``; ``options`` holds the proxy's parameters
    of that kind (a negative time or capacity: none). Raises ValueError naming a bad option,
    never the signing key; pymavlink is imported only for a MAVLink backend."""
    def opt(name: str) -> float | None:
        v = float(options[name])
        return v if v >= 0 else None

    if kind == "sim":
        return sim_vehicle(scenario, uav, Faults(
            fail_at_s=opt("fail_at_s"), battery_fault_at_s=opt("battery_fault_at_s"),
            battery_fault_drop_pct=float(options["battery_fault_drop_pct"]), link_lost_at_s=opt("link_lost_at_s")))
    if kind != "mavlink":
        raise ValueError(f"backend: {kind!r} is not one of {', '.join(BACKENDS)}")
    from .mavlink import MavlinkBackend

    if not options["connection"]:
        raise ValueError("backend mavlink needs the parameter connection")
    key, capacity = options["signing_key"], opt("battery_capacity_s")
    try:
        return MavlinkBackend(
            uav.id, options["connection"], target_system=int(options["target_system"]),
            target_component=int(options["target_component"]), autopilot=options["autopilot"],
            signing_key=str(key) if key not in (None, "") else None,
            heartbeat_timeout_s=float(options["heartbeat_timeout_s"]),
            connect_timeout_s=float(options["connect_timeout_s"]),
            battery_capacity_s=capacity if capacity else uav.endurance_s, airspace=scenario.airspace,
            origin=(scenario.origin_lat, scenario.origin_lon, scenario.origin_alt),
            turnaround_battery_pct=float(options["turnaround_battery_pct"]),
            turnaround_timeout_s=float(options["turnaround_timeout_s"]))
    except ValueError as exc:
        raise ValueError(f"mavlink backend: {exc}") from None
