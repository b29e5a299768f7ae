"""What the UAV proxy node asks of a vehicle backend, and what a backend reports back.

The proxy node translates a ``uav_fleet_msgs/Route`` into a :class:`FlightRoute`, hands it
to its backend (:mod:`.sim` or :mod:`.mavlink`) and publishes the :class:`VehicleStatus`
that :meth:`VehicleBackend.step` returns. Backends hold no ROS types.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Protocol


class VehicleState(enum.IntEnum):
    """Mission state of one UAV; values match ``uav_fleet_msgs/UavStatus``."""

    IDLE = 0
    TAKING_OFF = 1
    EN_ROUTE = 2
    COLLECTING = 3
    RETURNING = 4
    LANDED = 5
    FAILED = 6
    LOST = 7


#: States after which the vehicle takes no further part in the mission.
TERMINAL_STATES = frozenset({VehicleState.LANDED, VehicleState.FAILED, VehicleState.LOST})


@dataclass(frozen=True)
class FlightWaypoint:
    """A collection point to fly to, hover at for ``hover_s`` and read ``sensor_ids`` from."""

    cp_id: int
    x: float  # local ENU east (m)
    y: float  # local ENU north (m)
    lat: float
    lon: float
    hover_s: float
    sensor_ids: tuple[int, ...] = ()


@dataclass(frozen=True)
class FlightRoute:
    """The route one UAV flies: take off, visit ``waypoints`` in order, land at the dock."""

    uav_id: str
    plan_id: int
    waypoints: tuple[FlightWaypoint, ...]
    dock_x: float
    dock_y: float
    dock_lat: float
    dock_lon: float
    altitude_m: float = 30.0


@dataclass
class VehicleStatus:
    """A snapshot of one UAV as its backend sees it."""

    uav_id: str
    state: VehicleState
    x: float
    y: float
    z: float
    lat: float
    lon: float
    battery_s: float  # endurance left (s)
    battery_pct: float  # 0..100
    current_waypoint: int  # index into FlightRoute.waypoints, -1 before the first / after the last
    collected: list[int] = field(default_factory=list)  # sensor ids collected so far (cumulative)
    missed: dict[int, str] = field(default_factory=dict)  # sensor id -> reason it was not read
    detail: str = ""  # human-readable reason for FAILED / LOST / a denial


class VehicleBackend(Protocol):
    """The interface both backends implement; ``now`` is the node's (possibly simulated) time in s."""

    def load_route(self, route: FlightRoute, now: float) -> None:
        """Take a new route; in flight, the vehicle continues from where it is."""

    def start(self, now: float) -> None:
        """Take off and begin the loaded route."""

    def step(self, now: float) -> VehicleStatus:
        """Advance (simulator) or poll (autopilot) to time ``now`` and report the status."""

    def return_to_dock(self, now: float, reason: str) -> None:
        """Abandon the rest of the route and fly to the dock."""

    def close(self) -> None:
        """Release sockets, threads and other resources."""
