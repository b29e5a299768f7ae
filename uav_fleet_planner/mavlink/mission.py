"""A :class:`FlightRoute` as MAVLink mission items (take off, waypoints with hold time, land)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.vehicle import FlightRoute
from . import mavutil

mav = mavutil.mavlink

AUTOPILOTS = ("ardupilot", "px4")
#: ArduPilot stores a NAV_WAYPOINT hold as whole seconds (uint16): 122.2 s flies as 122 s.
HOLD_STEP_S = 1.0


def hold_s(hover_s: float) -> float:
    """The hold uploaded for a planned hover: rounded *up* to whole seconds, never short of it
    (float noise of 1e-6 s below a whole second is not a second more)."""
    return float(math.ceil(hover_s / HOLD_STEP_S - 1e-6) * HOLD_STEP_S) if hover_s > 0 else 0.0


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT's content; ``lat``/``lon`` in degrees, ``alt`` in m."""

    seq: int
    command: int
    frame: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat: float = 0.0
    lon: float = 0.0
    alt: float = 0.0
    current: int = 0
    autocontinue: int = 1


@dataclass(frozen=True)
class MissionPlan:
    """The items uploaded for a route and which item is which waypoint."""

    route: FlightRoute
    autopilot: str
    items: tuple[MissionItem, ...]
    takeoff_seq: int
    land_seq: int
    waypoint_seqs: tuple[int, ...]  # item seq of route.waypoints[i]

    def waypoint_index(self, seq: int) -> int:
        """Index into ``route.waypoints`` of mission item ``seq``, or -1 if it is not a waypoint."""
        first = self.waypoint_seqs[0] if self.waypoint_seqs else self.land_seq
        return seq - first if first <= seq < first + len(self.waypoint_seqs) else -1


def build_mission(route: FlightRoute, autopilot: str = "ardupilot", home_alt_m: float = 0.0) -> MissionPlan:
    """Items for ``route``: ArduPilot's seq 0 is the home position (the dock), PX4 has none; a
    turn point around a no-fly zone (:attr:`FlightWaypoint.pass_through`) is a waypoint with no hold."""
    if autopilot not in AUTOPILOTS:
        raise ValueError(f"autopilot must be one of {AUTOPILOTS}, not {autopilot!r}")
    rel = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT
    items: list[MissionItem] = []
    if autopilot == "ardupilot":
        items.append(MissionItem(0, mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_FRAME_GLOBAL,
                                 lat=route.dock_lat, lon=route.dock_lon, alt=home_alt_m))
    takeoff_seq = len(items)
    items.append(MissionItem(takeoff_seq, mav.MAV_CMD_NAV_TAKEOFF, rel,
                             lat=route.dock_lat, lon=route.dock_lon, alt=route.altitude_m))
    wp_seqs = []
    for wp in route.waypoints:
        wp_seqs.append(len(items))
        items.append(MissionItem(len(items), mav.MAV_CMD_NAV_WAYPOINT, rel, param1=hold_s(wp.hover_s),
                                 lat=wp.lat, lon=wp.lon, alt=route.altitude_m))
    land_seq = len(items)
    items.append(MissionItem(land_seq, mav.MAV_CMD_NAV_LAND, rel, lat=route.dock_lat, lon=route.dock_lon))
    return MissionPlan(route, autopilot, tuple(items), takeoff_seq, land_seq, tuple(wp_seqs))


def mission_differences(plan: MissionPlan, downloaded: list[MissionItem]) -> list[str]:
    """How the mission read back from the vehicle differs from ``plan`` (empty: the same).

    ArduPilot's item 0 is its home, not what was uploaded, and is not compared; positions are
    compared to 1e-7 degrees (the wire's resolution), altitudes to 1 cm, holds to 1 ms.
    """
    if len(downloaded) != len(plan.items):
        return [f"{len(downloaded)} items on the vehicle, {len(plan.items)} planned"]
    diffs = []
    first = 1 if plan.autopilot == "ardupilot" else 0
    for want, got in zip(plan.items[first:], downloaded[first:]):
        if (want.command, want.frame) != (got.command, got.frame):
            diffs.append(f"item {want.seq}: command/frame {got.command}/{got.frame}, planned {want.command}/{want.frame}")
        elif abs(want.lat - got.lat) > 1.5e-7 or abs(want.lon - got.lon) > 1.5e-7 or abs(want.alt - got.alt) > 0.01:
            diffs.append(f"item {want.seq}: at {got.lat:.7f},{got.lon:.7f},{got.alt:.2f}, "
                         f"planned {want.lat:.7f},{want.lon:.7f},{want.alt:.2f}")
        elif want.command == mav.MAV_CMD_NAV_WAYPOINT and abs(want.param1 - got.param1) > 1e-3:
            diffs.append(f"item {want.seq}: hold {got.param1:g} s, planned {want.param1:g} s")
    return diffs


def encode_item(conn, item: MissionItem, target_system: int, target_component: int,
                mission_type: int = mav.MAV_MISSION_TYPE_MISSION):
    """The MISSION_ITEM_INT message for ``item`` (lat/lon as degrees·1e7)."""
    return conn.mav.mission_item_int_encode(
        target_system, target_component, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4,
        int(round(item.lat * 1e7)), int(round(item.lon * 1e7)), item.alt, mission_type)
