"""A whole simulated mission with a geofence and a no-fly zone: the installed ``fleet`` flies it and
records it; the bag carries the zones as markers, the routes their turn points, and no recorded
pose of any UAV lies inside the zone or outside the fence."""

from __future__ import annotations

import socket
import subprocess
from pathlib import Path

import yaml

from uav_fleet_planner.core.plan import TURN_POINT_CP_ID
from uav_fleet_planner.nodes.recorder import msg_folder
from uav_fleet_planner.recording.bag import read_bag, typestore

ROOT = Path(__file__).resolve().parents[2]
FLEET = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner" / "fleet"
SCENARIO = ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml"
#: A wall between the western clump of sensors and uav_1's start on one side and the dock
#: (1000, 1000) on the other, clear of every sensor: uav_1 cannot reach the dock without a detour.
ZONE = ((690.0, 150.0), (750.0, 150.0), (750.0, 1850.0), (690.0, 1850.0))
FENCE = ((20.0, 20.0), (1980.0, 20.0), (1980.0, 1980.0), (20.0, 1980.0))


def _inside(x: float, y: float, square: tuple[tuple[float, float], ...]) -> bool:
    (x0, y0), (x1, y1) = square[0], square[2]
    return x0 < x < x1 and y0 < y < y1


def test_a_mission_with_a_zone_flies_around_it_and_records_the_airspace(tmp_path: Path) -> None:
    """Two UAVs, a no-fly wall across uav_1's way to the dock: the mission finishes, the
    plan has turn points, every pose in the bag keeps out of the wall and inside the fence, and
    ``fleet/markers`` carries the fence and the zone."""
    scenario = yaml.safe_load(SCENARIO.read_text())
    scenario["geofence"] = {"polygon": [list(p) for p in FENCE]}
    scenario["no_fly"] = [{"polygon": [list(p) for p in ZONE]}]
    scenario_file = tmp_path / "zoned.yaml"
    scenario_file.write_text(yaml.safe_dump(scenario))
    bag = tmp_path / "bag"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    run = subprocess.run([str(FLEET), "--scenario", str(scenario_file), "--count", "2", "--time-scale", "100",
                          "--record", str(bag), "--web-port", str(port), "--exit-when-finished"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "fleet: mission finished:" in run.stdout, run.stdout[-2000:]

    contents = read_bag(bag, typestore(msg_folder()))
    plans = [m for _, m in contents.messages["/fleet/plan"]]
    turns = [w for r in plans[0].routes for w in r.waypoints if w.cp_id == TURN_POINT_CP_ID]
    assert turns and all(len(w.sensor_ids) == 0 and w.departure_s == w.arrival_s for w in turns)
    poses = [(m.pose.position.x, m.pose.position.y) for topic in ("/uav_1/pose", "/uav_2/pose")
             for _, m in contents.messages[topic]]
    assert len(poses) > 40
    assert not [p for p in poses if _inside(*p, ZONE)], "a UAV flew into the no-fly zone"
    assert all(_inside(*p, FENCE) for p in poses), "a UAV left the geofence"
    markers = [m for _, arr in contents.messages["/fleet/markers"] for m in arr.markers]
    assert {"geofence", "no_fly"} <= {m.ns for m in markers}
    assert contents.messages["/fleet/progress"][-1][1].finished
