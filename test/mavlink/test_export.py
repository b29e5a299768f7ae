"""QGC .plan JSON and QGC WPL 110 export; the WPL round-trips through pymavlink's mavwp."""

from __future__ import annotations

import json

import pytest
from pymavlink import mavwp

from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.export import to_qgc_plan, to_wpl, write_route_files
from uav_fleet_planner.mavlink.mission import build_mission

mav = mavutil.mavlink


def test_qgc_plan_structure(route):
    r = route(hover_s=2.5)  # uploaded as a 3 s hold (whole seconds, rounded up)
    doc = json.loads(json.dumps(to_qgc_plan(r, "px4")))
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    m = doc["mission"]
    assert m["firmwareType"] == mav.MAV_AUTOPILOT_PX4 and m["version"] == 2
    assert m["plannedHomePosition"] == [r.dock_lat, r.dock_lon, 0.0]
    items = m["items"]
    assert [i["type"] for i in items] == ["SimpleItem"] * 5
    assert [i["command"] for i in items] == [mav.MAV_CMD_NAV_TAKEOFF] + [mav.MAV_CMD_NAV_WAYPOINT] * 3 + \
        [mav.MAV_CMD_NAV_LAND]
    assert [i["doJumpId"] for i in items] == [1, 2, 3, 4, 5]
    for item, wp in zip(items[1:4], r.waypoints):
        assert item["frame"] == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT and len(item["params"]) == 7
        assert item["params"][0] == 3.0 and item["params"][4:] == [wp.lat, wp.lon, r.altitude_m]
    assert to_qgc_plan(r)["mission"]["firmwareType"] == mav.MAV_AUTOPILOT_ARDUPILOTMEGA


def test_wpl_round_trips_through_mavwp(route, tmp_path):
    r = route(hover_s=7.0)
    path = tmp_path / "r.waypoints"
    path.write_text(to_wpl(r))
    loader = mavwp.MAVWPLoader()
    plan = build_mission(r, "ardupilot")
    assert loader.load(str(path)) == len(plan.items)
    for i, it in enumerate(plan.items):
        w = loader.wp(i)
        assert (w.seq, w.command, w.frame, w.autocontinue) == (it.seq, it.command, it.frame, it.autocontinue)
        assert w.param1 == pytest.approx(it.param1) and w.z == pytest.approx(it.alt)
        assert w.x == pytest.approx(it.lat, abs=1e-8) and w.y == pytest.approx(it.lon, abs=1e-8)
    assert loader.wp(0).current == 1  # home line


def test_write_route_files(route, tmp_path):
    plan_path, wpl_path = write_route_files(route(plan_id=4), tmp_path / "out")
    assert plan_path.name == "uav_1_4.plan" and wpl_path.name == "uav_1_4.waypoints"
    assert json.loads(plan_path.read_text())["fileType"] == "Plan"
    assert wpl_path.read_text().startswith("QGC WPL 110\n")


def test_export_from_plan_json_without_ros(tmp_path):
    """A plan JSON exports to QGC files through core.vehicle.flight_routes, no ROS module imported."""
    import subprocess
    import sys
    from pathlib import Path

    fixtures = Path(__file__).parents[1] / "core" / "fixtures"
    script = f"""
import json, sys
from uav_fleet_planner.core import PlannerSettings, SearchSettings, plan_mission
from uav_fleet_planner.core.plan import plan_from_json, plan_to_json
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.vehicle import flight_routes
from uav_fleet_planner.mavlink.export import write_route_files
sc = load_scenario({str(fixtures / 'tiny.yaml')!r})
plan = plan_from_json(plan_to_json(plan_mission(sc, PlannerSettings(SearchSettings(generations=5)))))
routes = flight_routes(plan, sc)
for u in plan.uavs:
    r = routes[u.uav_id]
    assert [w.cp_id for w in r.waypoints] == [s.cp_id for s in u.stops]
    assert [w.hover_s for w in r.waypoints] == [s.departure_s - s.arrival_s for s in u.stops]
    assert (r.dock_x, r.dock_y, r.altitude_m) == (sc.dock_x, sc.dock_y, sc.uav(u.uav_id).altitude_m)
    write_route_files(r, {str(tmp_path)!r})
assert not any(m.startswith(("rclpy", "uav_fleet_planner.nodes")) for m in sys.modules), "ROS imported"
print(len(routes))
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    n = int(out.stdout.split()[-1])
    assert n >= 1 and len(list(tmp_path.glob("*.plan"))) == n and len(list(tmp_path.glob("*.waypoints"))) == n
