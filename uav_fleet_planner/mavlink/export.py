"""Export a route as a QGroundControl ``.plan`` (JSON) and as QGC WPL 110 text (Mission Planner)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..core.vehicle import FlightRoute
from . import mavutil
from .mission import MissionItem, build_mission

mav = mavutil.mavlink

_FIRMWARE = {"ardupilot": mav.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": mav.MAV_AUTOPILOT_PX4}


def _param(v: float) -> float | None:
    return None if math.isnan(v) else v


def _simple_item(item: MissionItem, jump_id: int) -> dict:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": item.alt,
        "AltitudeMode": 1,
        "autoContinue": bool(item.autocontinue),
        "command": item.command,
        "doJumpId": jump_id,
        "frame": item.frame,
        "params": [_param(item.param1), _param(item.param2), _param(item.param3), _param(item.param4),
                   item.lat, item.lon, item.alt],
        "type": "SimpleItem",
    }


def to_qgc_plan(route: FlightRoute, autopilot: str = "ardupilot", home_alt_m: float = 0.0,
                cruise_speed: float = 10.0, hover_speed: float = 5.0) -> dict:
    """The route as a QGC plan document; home goes to ``plannedHomePosition``, not the items."""
    plan = build_mission(route, "px4", home_alt_m)  # the same items, without ArduPilot's home item
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": cruise_speed,
            "firmwareType": _FIRMWARE[autopilot],
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": hover_speed,
            "items": [_simple_item(it, i + 1) for i, it in enumerate(plan.items)],
            "plannedHomePosition": [route.dock_lat, route.dock_lon, home_alt_m],
            "vehicleType": mav.MAV_TYPE_QUADROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def to_wpl(route: FlightRoute, home_alt_m: float = 0.0) -> str:
    """QGC WPL 110 text: a tab-separated line per item, seq 0 the home position."""
    lines = ["QGC WPL 110"]
    for it in build_mission(route, "ardupilot", home_alt_m).items:
        cols = [it.seq, 1 if it.seq == 0 else 0, it.frame, it.command,
                it.param1, it.param2, it.param3, it.param4, f"{it.lat:.8f}", f"{it.lon:.8f}", it.alt,
                it.autocontinue]
        lines.append("\t".join(str(c) for c in cols))
    return "\n".join(lines) + "\n"


def write_route_files(route: FlightRoute, directory: str | Path, autopilot: str = "ardupilot") -> tuple[Path, Path]:
    """Write ``<uav_id>_<plan_id>.plan`` and ``.waypoints`` into ``directory``; return both paths."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    stem = f"{route.uav_id}_{route.plan_id}"
    plan_path, wpl_path = d / f"{stem}.plan", d / f"{stem}.waypoints"
    plan_path.write_text(json.dumps(to_qgc_plan(route, autopilot), indent=2))
    wpl_path.write_text(to_wpl(route))
    return plan_path, wpl_path
