"""What a UAV proxy asks of a vehicle backend, and what a backend reports back.

The proxy node translates a ``uav_fleet_msgs/Route`` into a :class:`FlightRoute`, and
:class:`~.session.VehicleSession` drives the backend (:mod:`.sim` or :mod:`.mavlink`) through
this protocol only; the node publishes the :class:`VehicleStatus` it returns. Backends hold no
ROS types, and nothing outside a backend asks which one it is.
"""

from __future__ import annotations

from typing import Mapping, Protocol, Sequence

from ..core.vehicle import FlightRoute, VehicleStatus
from .outcomes import Read, Upload
from .sensor_field import SimulatedSensor


class VehicleBackend(Protocol):
    """The interface both backends implement; ``now`` is the node's (possibly simulated) time in s."""

    #: Every hello/upload that ended, in order, when the backend times them itself (the sim);
    #: None when only its statuses say what was read or missed (an autopilot).
    uploads: Sequence[Upload] | None
    #: (sortie, sensor id) -> how each read its statuses report happened, when the backend knows
    #: (an autopilot's hover, from its own mission progress); None with ``uploads``.
    reads: Mapping[tuple[int, int], Read] | None

    @property
    def link_ok(self) -> bool:
        """False once the vehicle flies on unheard (the sim's injected link loss): the proxy then
        publishes nothing more. A link lost to an autopilot is a LOST status instead."""

    def load_route(self, route: FlightRoute, now: float) -> None:
        """Take a new route; in flight, the vehicle continues from where it is. Raises
        ValueError for a route the vehicle cannot hold."""

    def start(self, now: float) -> None:
        """Take off and begin the loaded route."""

    def step(self, now: float) -> VehicleStatus:
        """Advance (simulator) or poll (autopilot) to time ``now`` and report the status. Its
        ``plan_id`` is the plan of the route the vehicle has: a loaded route is the vehicle's at
        once on a simulator, on an autopilot once its upload is verified (or, landed, once the
        next sortie's route waits for its turnaround); None while it has none of ours."""

    def hold(self, now: float) -> VehicleStatus:
        """Its proxy stalled: the vehicle holds where it is, reading nothing, until :meth:`resume`
        or a new route; report the status."""

    def resume(self, now: float) -> None:
        """End a :meth:`hold` without a new route: fly on along the current one."""

    def return_to_dock(self, now: float, reason: str) -> None:
        """Abandon the rest of the route and fly to the dock."""

    def confirm_swap(self) -> str:
        """The operator says the vehicle on the dock got a fresh battery: its turnaround after a
        sortie is over. Returns what was confirmed; raises ValueError when there is nothing to
        confirm (not on the dock after a sortie, or a vehicle that recharges by itself)."""

    def update_sensor(self, sensor: SimulatedSensor) -> None:
        """What the planner's sensor network now says of one sensor (its data waiting, alive, or
        added at run time)."""

    def snapshot(self) -> dict | None:
        """The vehicle's state as JSON-ready data for the proxy's mission store; None when the
        vehicle keeps its own (an autopilot)."""

    def reattach(self, snapshot: dict | None, route: FlightRoute | None, started: bool,
                 read: Sequence[int], now: float) -> bool:
        """Carry on after the proxy restarted, from what it kept: the last :meth:`snapshot`, the
        route it had loaded, whether the vehicle had started and the sensors it reported read.
        True when the vehicle stood still while the proxy was down; False when it flew on."""

    def close(self) -> None:
        """Release sockets, threads and other resources."""
