"""The scenario's airspace as the autopilot's fence: MAVLink fence items (mission type FENCE).

The geofence is one inclusion polygon, each no-fly polygon an exclusion polygon and each no-fly
circle an exclusion circle, all at their true outline in lat/lon (the routes' margin is the
planner's, not the autopilot's). ArduCopter then enforces them once ``FENCE_ENABLE`` is 1 and
``FENCE_TYPE`` has the polygon bit (:func:`fence_params`).
"""

from __future__ import annotations

import pymap3d

from ..core.airspace import Airspace, NoFlyCircle
from . import mavutil
from .mission import MissionItem

mav = mavutil.mavlink

#: ArduPilot FENCE_TYPE bits (AC_Fence): max altitude, circle around home, polygons, min altitude.
FENCE_TYPE_POLYGON = 4
#: ArduCopter FENCE_ACTION on a breach: 1 = RTL, or land when RTL is impossible.
FENCE_ACTION_RTL = 1
#: Positions are compared to this (degrees, the wire's 1e-7 plus rounding); radii to 1 cm.
LATLON_TOL = 1.5e-7
RADIUS_TOL_M = 0.01


def build_fence(airspace: Airspace, origin: tuple[float, float, float]) -> tuple[MissionItem, ...]:
    """The fence items of ``airspace`` (local ENU m around ``origin`` = lat, lon, alt): the
    geofence's vertices (INCLUSION, param1 = vertex count, param2 = group 0), then per zone its
    vertices (EXCLUSION, param1 = count) or its centre (CIRCLE_EXCLUSION, param1 = radius m)."""
    lat0, lon0, alt0 = origin
    items: list[MissionItem] = []

    def point(command: int, x: float, y: float, param1: float) -> None:
        lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, lat0, lon0, alt0)
        items.append(MissionItem(len(items), command, mav.MAV_FRAME_GLOBAL, param1=param1,
                                 lat=float(lat), lon=float(lon)))

    if airspace.geofence is not None:
        for x, y in airspace.geofence:
            point(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, x, y, len(airspace.geofence))
    for zone in airspace.no_fly:
        if isinstance(zone, NoFlyCircle):
            point(mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, zone.x, zone.y, zone.radius_m)
        else:
            for x, y in zone.vertices:
                point(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, x, y, len(zone.vertices))
    return tuple(items)


def fence_differences(planned: tuple[MissionItem, ...], downloaded: list[MissionItem]) -> list[str]:
    """How the fence read back from the vehicle differs from ``planned`` (empty: the same):
    command, position to :data:`LATLON_TOL`, vertex count exactly, radius to :data:`RADIUS_TOL_M`
    (the frame and altitude are not compared: a fence has none)."""
    if len(downloaded) != len(planned):
        return [f"{len(downloaded)} fence items on the vehicle, {len(planned)} planned"]
    diffs = []
    for want, got in zip(planned, downloaded):
        if want.command != got.command:
            diffs.append(f"fence item {want.seq}: command {got.command}, planned {want.command}")
        elif abs(want.lat - got.lat) > LATLON_TOL or abs(want.lon - got.lon) > LATLON_TOL:
            diffs.append(f"fence item {want.seq}: at {got.lat:.7f},{got.lon:.7f}, planned {want.lat:.7f},{want.lon:.7f}")
        elif want.command == mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION and abs(want.param1 - got.param1) > RADIUS_TOL_M:
            diffs.append(f"fence item {want.seq}: radius {got.param1:g} m, planned {want.param1:g} m")
        elif want.command != mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION and round(got.param1) != round(want.param1):
            diffs.append(f"fence item {want.seq}: {got.param1:g} vertices, planned {want.param1:g}")
    return diffs


def fence_params(enabled: float, fence_type: float) -> dict[str, float]:
    """ArduCopter parameters that enforce the uploaded fence, given its ``FENCE_ENABLE`` and
    ``FENCE_TYPE``: enabled, the polygon bit added to the fences already in force (none when it
    was disabled: its circle around home and altitude limit were not in force), RTL on a breach."""
    in_force = int(fence_type) if int(enabled) else 0
    return {"FENCE_TYPE": float(in_force | FENCE_TYPE_POLYGON), "FENCE_ACTION": float(FENCE_ACTION_RTL),
            "FENCE_ENABLE": 1.0}
