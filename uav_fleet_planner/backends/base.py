"""What the UAV proxy node asks of a vehicle backend, and what a backend reports back.

The proxy node translates a ``uav_fleet_msgs/Route`` into a :class:`FlightRoute`, hands it
to its backend (:mod:`.sim` or :mod:`.mavlink`) and publishes the :class:`VehicleStatus`
that :meth:`VehicleBackend.step` returns. Backends hold no ROS types.
"""

from __future__ import annotations

from typing import Protocol

from ..core.vehicle import (  # noqa: F401  (re-exported for older imports)
    TERMINAL_STATES as TERMINAL_STATES,
    FlightRoute as FlightRoute,
    FlightWaypoint as FlightWaypoint,
    VehicleState as VehicleState,
    VehicleStatus as VehicleStatus,
)


class VehicleBackend(Protocol):
    """The interface both backends implement; ``now`` is the node's (possibly simulated) time in s."""

    def load_route(self, route: FlightRoute, now: float) -> None:
        """Take a new route; in flight, the vehicle continues from where it is."""

    def start(self, now: float) -> None:
        """Take off and begin the loaded route."""

    def step(self, now: float) -> VehicleStatus:
        """Advance (simulator) or poll (autopilot) to time ``now`` and report the status."""

    def hold(self, now: float) -> VehicleStatus:
        """Its proxy stalled: the vehicle holds where it is, reading nothing, until :meth:`resume`
        or a new route; report the status."""

    def resume(self, now: float) -> None:
        """End a :meth:`hold` without a new route: fly on along the current one."""

    def return_to_dock(self, now: float, reason: str) -> None:
        """Abandon the rest of the route and fly to the dock."""

    def close(self) -> None:
        """Release sockets, threads and other resources."""
