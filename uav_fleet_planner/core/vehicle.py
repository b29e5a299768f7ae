"""The vehicle as the mission sees it: states, the route a UAV flies and its reported status.

Shared by the ROS-free core (drop-out checks, flight log), the MAVLink wire code and the
vehicle backends; :func:`flight_routes` builds the routes of a plan without ROS (QGC export
from a plan JSON).
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field

from .plan import TURN_POINT_CP_ID, Plan
from .scenario import Scenario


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
    """A collection point to fly to, hover at for ``hover_s`` and read ``sensor_ids`` from; or
    a turn point around a no-fly zone (``cp_id`` :data:`.plan.TURN_POINT_CP_ID`), flown through
    with no hover and no sensors."""

    cp_id: int
    x: float  # local ENU east (m)
    y: float  # local ENU north (m)
    lat: float
    lon: float
    hover_s: float
    sensor_ids: tuple[int, ...] = ()

    @property
    def pass_through(self) -> bool:
        """A turn point: flown through, not a collection point."""
        return self.cp_id == TURN_POINT_CP_ID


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
    plan_id: int | None = None  # plan of the route the vehicle really flies (None: the backend cannot tell)
    sortie: int = 0  # the backend's sorties after a landing; collected and missed count this one's only


def flight_routes(plan: Plan, scenario: Scenario) -> dict[str, FlightRoute]:
    """The :class:`FlightRoute` of every UAV of ``plan`` (a dead UAV's has no waypoints)."""
    altitude = {u.id: u.altitude_m for u in scenario.uavs}
    dock_lat, dock_lon = scenario.to_geodetic(scenario.dock_x, scenario.dock_y)
    return {
        u.uav_id: FlightRoute(
            uav_id=u.uav_id, plan_id=int(plan.plan_id),
            waypoints=tuple(
                FlightWaypoint(cp_id=int(s.cp_id), x=float(s.x), y=float(s.y), lat=float(s.lat), lon=float(s.lon),
                               hover_s=float(s.departure_s - s.arrival_s), sensor_ids=tuple(int(i) for i in s.sensor_ids))
                for s in (u.stops if u.alive else [])),
            dock_x=float(u.dock_x), dock_y=float(u.dock_y), dock_lat=float(dock_lat), dock_lon=float(dock_lon),
            altitude_m=float(altitude.get(u.uav_id, 30.0)),
        )
        for u in plan.uavs
    }


def route_to_data(route: FlightRoute) -> dict:
    """A route as JSON-ready data (for the mission store); :func:`route_from_data` reads it."""
    return asdict(route)


def route_from_data(data: dict) -> FlightRoute:
    """The :class:`FlightRoute` written by :func:`route_to_data`."""
    waypoints = tuple(FlightWaypoint(**{**w, "sensor_ids": tuple(w["sensor_ids"])}) for w in data["waypoints"])
    return FlightRoute(**{**data, "waypoints": waypoints})
