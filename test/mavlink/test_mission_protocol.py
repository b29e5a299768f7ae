"""Mission upload and command protocol against the emulator over loopback UDP."""

from __future__ import annotations

import pytest

from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.mission import build_mission
from uav_fleet_planner.mavlink.protocol import CommandError, MissionUploadError, send_command, upload_mission

mav = mavutil.mavlink


def _check_items(emu, plan):
    assert [m.seq for m in emu.mission] == [it.seq for it in plan.items]
    assert [m.command for m in emu.mission] == [it.command for it in plan.items]
    for m, it in zip(emu.mission, plan.items):
        if plan.autopilot == "ardupilot" and it.seq == 0:
            continue  # ArduPilot keeps its own home at item 0
        assert m.x == int(round(it.lat * 1e7)) and m.y == int(round(it.lon * 1e7))
        assert m.param1 == pytest.approx(it.param1) and m.z == pytest.approx(it.alt)


def test_mission_items_layout(route):
    route = route(hover_s=4.2)
    ap, px4 = build_mission(route, "ardupilot"), build_mission(route, "px4")
    assert [i.command for i in ap.items] == [mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_TAKEOFF] + \
        [mav.MAV_CMD_NAV_WAYPOINT] * 3 + [mav.MAV_CMD_NAV_LAND]
    assert ap.items[0].frame == mav.MAV_FRAME_GLOBAL and ap.items[0].lat == route.dock_lat  # home
    assert [i.command for i in px4.items] == [i.command for i in ap.items[1:]]
    assert ap.waypoint_seqs == (2, 3, 4) and px4.waypoint_seqs == (1, 2, 3)
    assert all(ap.items[s].param1 == 5.0 for s in ap.waypoint_seqs)  # 4.2 s rounded up to whole seconds
    assert ap.items[ap.takeoff_seq].alt == route.altitude_m and ap.items[ap.land_seq].alt == 0
    assert ap.waypoint_index(3) == 1 and ap.waypoint_index(1) == -1 and ap.waypoint_index(5) == -1


@pytest.mark.parametrize("autopilot,legacy", [("ardupilot", False), ("ardupilot", True), ("px4", False)])
def test_upload(port, vehicle, gcs, route, autopilot, legacy):
    link = gcs(port)
    emu = vehicle(port, autopilot=autopilot, legacy_requests=legacy)
    assert link.wait_heartbeat(3)
    plan = build_mission(route(), autopilot)
    upload_mission(link, plan.items)
    _check_items(emu, plan)
    assert emu.received.get("MISSION_ITEM_INT") == len(plan.items)
    assert emu.received.get("MISSION_COUNT") == 1


def test_upload_with_20_percent_drop_both_ways(port, vehicle, gcs, route):
    link = gcs(port)
    emu = vehicle(port, drop_rate=0.2, seed=7)
    assert link.wait_heartbeat(5)
    plan = build_mission(route(points=[(10.0 * i, 5.0 * i) for i in range(1, 9)]))
    upload_mission(link, plan.items)
    _check_items(emu, plan)
    assert emu.dropped > 0


def test_nack_names_mission_result(port, vehicle, gcs, route):
    link = gcs(port)
    vehicle(port, mission_result=mav.MAV_MISSION_NO_SPACE)
    assert link.wait_heartbeat(3)
    with pytest.raises(MissionUploadError, match="MAV_MISSION_NO_SPACE") as err:
        upload_mission(link, build_mission(route()).items)
    assert err.value.result == mav.MAV_MISSION_NO_SPACE


def test_upload_times_out_without_vehicle(port, gcs, route):
    link = gcs(port)
    with pytest.raises(MissionUploadError, match=r"timeout \(no answer after 2 resends of 0.1 s\)"):
        upload_mission(link, build_mission(route()).items, timeout=0.1, retries=2)


def test_command_denial_names_result(port, vehicle, gcs):
    link = gcs(port)
    vehicle(port, deny_arming=True, gps_fix_delay_s=0.0)
    assert link.wait_heartbeat(3)
    with pytest.raises(CommandError, match="MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_DENIED") as err:
        send_command(link, mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
    assert err.value.result == mav.MAV_RESULT_DENIED


def test_command_without_ack_retries_then_fails(port, gcs):
    link = gcs(port)
    with pytest.raises(CommandError, match="no COMMAND_ACK"):
        send_command(link, mav.MAV_CMD_MISSION_START, (), timeout=0.1, retries=2)
