"""The airspace as fence items, their comparison and the parameters that enforce them (no vehicle)."""

from __future__ import annotations

import dataclasses
import math

import pymap3d
import pytest

from uav_fleet_planner.core.airspace import Airspace, NoFlyCircle, NoFlyPolygon
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.fence import FENCE_TYPE_POLYGON, build_fence, fence_differences, fence_params
from uav_fleet_planner.mavlink.mission import MissionItem, encode_item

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
