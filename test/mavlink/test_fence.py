"""The airspace as fence items, their comparison and the parameters that enforce them (no vehicle)."""

from __future__ import annotations

import dataclasses
import math

import pymap3d
import pytest

from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.core.airspace import Airspace, NoFlyCircle, NoFlyPolygon
from uav_fleet_planner.core.vehicle import VehicleState
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.fence import FENCE_TYPE_POLYGON, build_fence, fence_differences, fence_params
from uav_fleet_planner.mavlink.mission import MissionItem, build_mission, encode_item, mission_differences

from .conftest import HOME

mav = mavutil.mavlink
ORIGIN = (-35.363261, 149.165230, 584.0)
FENCE = ((-100.0, -100.0), (300.0, -100.0), (300.0, 250.0), (-100.0, 250.0))
SQUARE = ((100.0, 50.0), (150.0, 50.0), (150.0, 100.0), (100.0, 100.0))


def _airspace():
    return Airspace(FENCE, (NoFlyPolygon(SQUARE), NoFlyCircle(200.0, 150.0, 30.0)))


def test_fence_items_are_the_fence_then_each_zone_in_lat_lon():
    items = build_fence(_airspace(), ORIGIN)
    inc, exc = mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    assert [i.command for i in items] == [inc] * 4 + [exc] * 4 + [mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert [i.seq for i in items] == list(range(9))
    assert [i.param1 for i in items] == [4] * 8 + [30.0]  # vertex counts, then the radius
    for item, (x, y) in zip(items, FENCE + SQUARE + ((200.0, 150.0),)):
        e, n, _ = pymap3d.geodetic2enu(item.lat, item.lon, ORIGIN[2], *ORIGIN)
        assert math.hypot(e - x, n - y) < 1e-3
    assert all(i.frame == mav.MAV_FRAME_GLOBAL for i in items)


def test_no_fence_no_zones_no_items_and_zones_without_a_fence():
    assert build_fence(Airspace(), ORIGIN) == ()
    items = build_fence(Airspace(None, (NoFlyCircle(0.0, 0.0, 5.0),)), ORIGIN)
    assert [i.command for i in items] == [mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert (items[0].lat, items[0].lon) == pytest.approx(ORIGIN[:2], abs=1e-9)


def _wire(item: MissionItem) -> MissionItem:
    """``item`` as it comes back over MAVLink: lat/lon int32 1e7, params float32."""
    conn = mavutil.mavlink_connection("udpout:127.0.0.1:9", source_system=255)
    msg = conn.mav.decode(bytearray(encode_item(conn, item, 1, 1, mav.MAV_MISSION_TYPE_FENCE).pack(conn.mav)))
    conn.close()
    return MissionItem(msg.seq, msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4,
                       msg.x * 1e-7, msg.y * 1e-7, msg.z)


def test_a_fence_read_back_over_the_wire_equals_the_plan():
    items = build_fence(_airspace(), ORIGIN)
    assert fence_differences(items, [_wire(i) for i in items]) == []


def test_each_difference_is_named():
    items = build_fence(_airspace(), ORIGIN)
    back = list(items)
    assert fence_differences(items, back[:-1]) == ["8 fence items on the vehicle, 9 planned"]
    moved = back.copy()
    moved[2] = dataclasses.replace(moved[2], lat=moved[2].lat + 1e-6)
    assert len(fence_differences(items, moved)) == 1
    assert fence_differences(items, moved)[0].startswith("fence item 2: at ")
    wider = back[:-1] + [dataclasses.replace(back[-1], param1=31.0)]
    assert fence_differences(items, wider) == ["fence item 8: radius 31 m, planned 30 m"]
    fewer = back.copy()
    fewer[5] = dataclasses.replace(fewer[5], param1=3.0)
    assert fence_differences(items, fewer) == ["fence item 5: 3 vertices, planned 4"]
    other = back.copy()
    other[0] = dataclasses.replace(other[0], command=mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    assert fence_differences(items, other)[0].startswith("fence item 0: command 5002, planned 5001")
    # frame and altitude are not a fence's: not compared
    assert fence_differences(items, [dataclasses.replace(i, frame=5, alt=12.0) for i in back]) == []


@pytest.mark.parametrize("enabled,fence_type,want", [
    (0, 7, FENCE_TYPE_POLYGON),  # off: its home circle and altitude limit were not in force
    (1, 3, 3 | FENCE_TYPE_POLYGON),  # on: kept, the polygons added
    (1, 7, 7),
])
def test_fence_params_add_the_polygon_bit_to_the_fences_in_force(enabled, fence_type, want):
    assert fence_params(enabled, fence_type) == {"FENCE_TYPE": want, "FENCE_ACTION": 1.0, "FENCE_ENABLE": 1.0}
    assert list(fence_params(enabled, fence_type))[-1] == "FENCE_ENABLE"  # enabled once the rest is set


def _stored(msgs) -> list[MissionItem]:
    return [MissionItem(m.seq, m.command, m.frame, m.param1, m.param2, m.param3, m.param4, m.x * 1e-7, m.y * 1e-7,
                        m.z) for m in msgs]


def test_the_backend_gives_the_vehicle_its_fence_and_mission_and_enforces_the_fence(port, vehicle, route, until):
    """Against the emulator: the fence is stored as the airspace's, then the mission; ArduCopter's
    disabled fence (FENCE_TYPE 7) becomes the polygons alone, enabled, RTL on a breach. A second
    backend (a restarted proxy) finds the fence there and does not upload it again."""
    origin = (HOME[0], HOME[1], 0.0)
    emu = vehicle(port, drop_rate=0.05, seed=3)
    r = route()
    for attempt in range(2):
        b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", airspace=_airspace(), origin=origin)
        try:
            before = emu.fence
            b.load_route(r, 0.0)
            st = until(lambda: (s := b.step(0.0)).plan_id == r.plan_id or s.state == VehicleState.FAILED, 30.0)
            assert st and b.step(0.0).plan_id == r.plan_id, b.step(0.0)
        finally:
            b.close()
        assert fence_differences(build_fence(_airspace(), origin), _stored(emu.fence)) == []
        assert mission_differences(build_mission(r), _stored(emu.mission)) == []
        assert emu.params == {"FENCE_ENABLE": 1.0, "FENCE_TYPE": float(FENCE_TYPE_POLYGON), "FENCE_ACTION": 1.0}
        if attempt == 1:
            assert emu.fence is before  # not uploaded again


def test_no_airspace_no_fence_and_no_parameter_touched(port, vehicle, route, until):
    emu = vehicle(port)
    b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", airspace=Airspace(), origin=(HOME[0], HOME[1], 0.0))
    try:
        r = route()
        b.load_route(r, 0.0)
        assert until(lambda: b.step(0.0).plan_id == r.plan_id, 30.0), b.step(0.0)
    finally:
        b.close()
    assert b.fence == () and emu.fence == [] and emu.params["FENCE_ENABLE"] == 0.0


def test_a_vehicle_that_keeps_its_fence_disabled_fails_naming_the_parameter(port, vehicle, route, until):
    emu = vehicle(port, read_only_params=("FENCE_ENABLE",))
    b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", airspace=_airspace(), origin=(HOME[0], HOME[1], 0.0),
                       command_timeout_s=0.3, command_retries=1)
    try:
        b.load_route(route(), 0.0)
        assert until(lambda: b.step(0.0).state == VehicleState.FAILED, 30.0), b.step(0.0)
        assert b.step(0.0).detail == "parameter FENCE_ENABLE: set to 1, the vehicle kept 0"
    finally:
        b.close()
    assert emu.mission == []  # no mission flown without its fence
