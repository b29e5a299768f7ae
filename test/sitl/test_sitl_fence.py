"""The airspace as the autopilot's own fence, on ArduCopter 4.5.6 SITL (see conftest.py).

The MAVLink backend (no ROS graph: the bridge alone) loads a route with a geofence and no-fly
zones; the test reads the vehicle through its own link on SERIAL1: the fence downloaded equals
the airspace, the parameters enforce it, and a vehicle flown straight at a zone is turned back by
the autopilot itself (fence breach -> RTL).
"""

from __future__ import annotations

import time

import pymap3d
import pytest

from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.core.airspace import Airspace, NoFlyCircle, NoFlyPolygon
from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint, VehicleState
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.fence import FENCE_TYPE_POLYGON, build_fence, fence_differences
from uav_fleet_planner.mavlink.link import MavLink
from uav_fleet_planner.mavlink.protocol import download_mission, get_param, set_message_interval

pytestmark = pytest.mark.sitl
mav = mavutil.mavlink
HOME = (-37.8278, 145.3525, 500.0)
COPTER_RTL = 6
WAYPOINT = (80.0, 0.0)  # beyond ZONE, straight through it from the dock
#: The square zone the test flies at (local m around HOME) and the fence around everything.
ZONE = ((30.0, -15.0), (50.0, -15.0), (50.0, 15.0), (30.0, 15.0))
AIRSPACE = Airspace(((-120.0, -120.0), (120.0, -120.0), (120.0, 120.0), (-120.0, 120.0)),
                    (NoFlyPolygon(ZONE), NoFlyCircle(-60.0, 60.0, 20.0)))


def route_to(x: float, y: float) -> FlightRoute:
    """Dock at HOME, one waypoint at local (x, y), 10 m up."""
    lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, *HOME)
    return FlightRoute("uav_1", 1, (FlightWaypoint(0, x, y, float(lat), float(lon), 2.0, (1,)),),
                       0.0, 0.0, HOME[0], HOME[1], 10.0)


def wait_for(cond, timeout: float, period: float = 0.05):
    deadline = time.monotonic() + timeout
    while not (v := cond()) and time.monotonic() < deadline:
        time.sleep(period)
    return v


def gcs_link(v) -> MavLink:
    """The test's own ground station on the vehicle's SERIAL1."""
    link = MavLink(f"tcp:127.0.0.1:{v.gcs_port}", target_system=v.sysid, source_system=250)
    assert link.wait_heartbeat(10.0), "no HEARTBEAT on SERIAL1"
    set_message_interval(link, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 4.0)
    return link


def loaded(backend: MavlinkBackend, route: FlightRoute, timeout: float) -> None:
    """Until the route is the vehicle's (fence and mission up and verified)."""
    backend.load_route(route, 0.0)
    st = wait_for(lambda: (s := backend.step(0.0)).plan_id == route.plan_id or s.state == VehicleState.FAILED and s,
                  timeout)
    assert st and backend.step(0.0).plan_id == route.plan_id, backend.step(0.0)


def test_the_fence_on_the_vehicle_equals_the_airspace_and_is_enforced(sitl):
    v = sitl(0, 1, HOME)
    backend = MavlinkBackend("uav_1", f"tcp:127.0.0.1:{v.port}", airspace=AIRSPACE, origin=HOME)
    link = None
    try:
        t = time.monotonic()
        loaded(backend, route_to(0.0, 60.0), 120.0)
        up_s = time.monotonic() - t
        link = gcs_link(v)
        got = download_mission(link, mission_type=mav.MAV_MISSION_TYPE_FENCE)
        want = build_fence(AIRSPACE, HOME)
        assert len(want) == 9 and fence_differences(want, got) == [], got
        assert get_param(link, "FENCE_ENABLE") == 1
        assert int(get_param(link, "FENCE_TYPE")) & FENCE_TYPE_POLYGON
        assert get_param(link, "FENCE_ACTION") == 1
        print(f"\nSITL x{v.speedup:g}: connect + fence ({len(want)} items) + mission up and verified {up_s:.1f} s wall")
    finally:
        backend.close()
        if link is not None:
            link.close()


def test_a_vehicle_flown_at_a_zone_is_turned_back_by_the_autopilot(sitl):
    """A mission leg straight through ZONE (no detour: the route is made by hand): ArduCopter
    itself sees the exclusion polygon breached (within ``FENCE_MARGIN`` of it), says so and switches
to RTL: the mission stops and the vehicle turns for home. It brakes from cruise speed first, so it
does get into the zone (measured: up to its far side, 20 m in, at ArduCopter's default
WPNAV_SPEED/ACCEL) — the autopilot's fence is the backstop, the planner's margin the rule."""
    v = sitl(0, 1, HOME)
    backend = MavlinkBackend("uav_1", f"tcp:127.0.0.1:{v.port}", airspace=AIRSPACE, origin=HOME,
                             position_timeout_s=300.0)
    link = None
    try:
        loaded(backend, route_to(*WAYPOINT), 120.0)
        link = gcs_link(v)
        texts: list[str] = []
        east = [-1.0, -1.0]  # furthest east the vehicle got, and where it is now (m)
        with link.subscribe({"STATUSTEXT", "GLOBAL_POSITION_INT"}) as sub:
            backend.start(0.0)

            def read() -> None:
                msg = sub.get(0.1)
                if msg is not None and msg.get_type() == "STATUSTEXT":
                    texts.append(msg.text)
                elif msg is not None:
                    e, _, _ = pymap3d.geodetic2enu(msg.lat * 1e-7, msg.lon * 1e-7, HOME[2], *HOME)
                    east[:] = max(east[0], float(e)), float(e)

            def rtl() -> bool:
                read()
                return link.telemetry().custom_mode == COPTER_RTL and link.telemetry().armed

            assert wait_for(rtl, 400.0, period=0.0), (texts, backend.step(0.0))
            # on the way home: 5 m back west of the furthest point
            assert wait_for(lambda: read() or east[1] < east[0] - 5.0, 120.0, period=0.0), east
        assert any("fence breach" in t.lower() for t in texts), texts
        assert east[0] < WAYPOINT[0] - 10.0, f"flew on to its waypoint: {east[0]:.1f} m east"
        print(f"\nSITL x{v.speedup:g}: RTL on the fence breach; furthest east {east[0]:.1f} m "
              f"(the zone {ZONE[0][0]:g}-{ZONE[1][0]:g} m); STATUSTEXT {[t for t in texts if 'ence' in t]}")
    finally:
        backend.close()
        if link is not None:
            link.close()
