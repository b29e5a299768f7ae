"""The emulator behaves as ArduCopter does, seen from a raw pymavlink socket on loopback."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.protocol import CommandError, send_command, set_message_interval

mav = mavutil.mavlink
ROOT = Path(__file__).parents[2]


def collect(link, types, done, timeout=10.0):
    """Messages of ``types`` from the vehicle until ``done(messages)`` holds (at most ``timeout`` s)."""
    out = []
    with link.subscribe(types) as sub:
        deadline = time.monotonic() + timeout
        while not done(out) and (left := deadline - time.monotonic()) > 0:
            m = sub.get(left)
            if m is not None:
                out.append(m)
    return out


def count(kind):
    """``done`` for :func:`collect`: ``n`` messages of type ``kind`` arrived."""
    return lambda n: lambda msgs: sum(m.get_type() == kind for m in msgs) >= n


heartbeats = count("HEARTBEAT")


def test_heartbeats_and_no_streams_until_requested(port, vehicle, gcs):
    link = gcs(port)
    vehicle(port, gps_fix_delay_s=0.0)
    assert link.wait_heartbeat(3)
    got = collect(link, {"HEARTBEAT", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS"}, heartbeats(2))
    assert [m.get_type() for m in got] == ["HEARTBEAT"] * 2
    hb = got[0]
    assert hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.type == mav.MAV_TYPE_QUADROTOR
    assert mavutil.mode_string_v10(hb) == "STABILIZE" and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    set_message_interval(link, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
    got = collect(link, {"HEARTBEAT", "GLOBAL_POSITION_INT"}, heartbeats(3), timeout=15.0)
    kinds = "".join("H" if m.get_type() == "HEARTBEAT" else "p" for m in got)
    # faster than the 1 Hz HEARTBEAT (several between two of them), never faster than asked
    # (the vehicle's own time_boot_ms stamps at least 100 ms apart)
    assert max(len(run) for run in kinds.split("H")[1:-1]) >= 5, kinds
    stamps = [m.time_boot_ms for m in got if m.get_type() == "GLOBAL_POSITION_INT"]
    assert all(b - a >= 99 for a, b in zip(stamps, stamps[1:])), stamps
    set_message_interval(link, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 0)  # stop
    # one socket, in order: the ACK came after the last GLOBAL_POSITION_INT; a HEARTBEAT later, none
    assert [m.get_type() for m in collect(link, {"HEARTBEAT", "GLOBAL_POSITION_INT"}, heartbeats(1))] == ["HEARTBEAT"]
    with pytest.raises(CommandError, match="MAV_RESULT_FAILED"):
        set_message_interval(link, mav.MAVLINK_MSG_ID_ATTITUDE, 4.0)  # not emulated


def test_position_zero_until_fix_then_guided_and_arming_allowed(port, vehicle, gcs, until):
    link = gcs(port)
    vehicle(port, gps_fix_delay_s=3.0, ekf_settle_s=0.0, prearm_delay_s=0.0)
    assert link.wait_heartbeat(3)
    set_message_interval(link, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 20.0)
    first = collect(link, {"GLOBAL_POSITION_INT"}, count("GLOBAL_POSITION_INT")(1))
    assert first and all(m.lat == 0 and m.lon == 0 for m in first)
    guided = (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
    with pytest.raises(CommandError, match="MAV_CMD_DO_SET_MODE: MAV_RESULT_FAILED"):
        send_command(link, mav.MAV_CMD_DO_SET_MODE, guided)
    with pytest.raises(CommandError, match="MAV_RESULT_FAILED"):
        send_command(link, mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
    assert until(lambda: link.telemetry().position_valid, 10.0)
    tel = link.telemetry()
    assert tel.lat == pytest.approx(-35.363261, abs=1e-6) and tel.lon == pytest.approx(149.165230, abs=1e-6)
    send_command(link, mav.MAV_CMD_DO_SET_MODE, guided)
    send_command(link, mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
    hb = collect(link, {"HEARTBEAT"}, heartbeats(1))[-1]  # sent after the ACK
    assert mavutil.mode_string_v10(hb) == "GUIDED" and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


def test_guided_falls_back_while_ekf_settles(port, vehicle, gcs, until):
    link = gcs(port)
    emu = vehicle(port, gps_fix_delay_s=0.0, ekf_settle_s=5.0)
    assert link.wait_heartbeat(3)
    send_command(link, mav.MAV_CMD_DO_SET_MODE, (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4))  # accepted ...
    assert emu.modes[-1] == "GUIDED"
    assert until(lambda: emu.mode == "STABILIZE", 5.0)  # ... but reverted, as ArduCopter right after boot


def test_rerequests_on_timeout_and_invalid_sequence(port, vehicle, gcs):
    link = gcs(port)
    vehicle(port, item_timeout_s=0.2, legacy_requests=False)
    assert link.wait_heartbeat(3)
    with link.subscribe({"MISSION_REQUEST_INT", "MISSION_ACK"}) as sub:
        link.send(link.conn.mav.mission_count_encode(1, 1, 3, mav.MAV_MISSION_TYPE_MISSION))
        reqs = []
        deadline = time.monotonic() + 10.0
        while len(reqs) < 3 and time.monotonic() < deadline:  # asked again after each 0.2 s unanswered
            m = sub.get(0.05)
            if m is not None:
                reqs.append(m)
        assert len(reqs) == 3 and all(r.get_type() == "MISSION_REQUEST_INT" and r.seq == 0 for r in reqs)
        link.send(link.conn.mav.mission_item_int_encode(1, 1, 2, 3, 16, 0, 1, 0, 0, 0, 0, 0, 0, 10, 0))
        deadline = time.monotonic() + 10.0
        ack = None
        while ack is None and time.monotonic() < deadline:
            m = sub.get(0.05)
            ack = m if m is not None and m.get_type() == "MISSION_ACK" else None
    assert ack is not None and ack.type == mav.MAV_MISSION_INVALID_SEQUENCE


def test_packet_drop_rate_is_seeded(port, vehicle, gcs):
    link = gcs(port)
    emu = vehicle(port, drop_rate=0.5, seed=1, heartbeat_hz=50.0)
    got = collect(link, {"HEARTBEAT"}, heartbeats(40), timeout=30.0)
    sent, dropped = emu.sent, emu.dropped
    assert sent - 2 <= len(got) <= sent  # loopback itself loses nothing
    assert 0.35 < dropped / (sent + dropped) < 0.65 and sent + dropped > 50


def test_runs_as_a_module(port, gcs):
    link = gcs(port)
    proc = subprocess.Popen([sys.executable, "-m", "uav_fleet_planner.testing.emulator",
                             "--connection", f"udpout:127.0.0.1:{port}", "--autopilot", "px4",
                             "--gps-delay", "0", "--duration", "120"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert link.wait_heartbeat(60)  # bounds the start of a Python process only
        assert link.telemetry().autopilot == mav.MAV_AUTOPILOT_PX4
        set_message_interval(link, mav.MAVLINK_MSG_ID_BATTERY_STATUS, 5.0)
        assert collect(link, {"BATTERY_STATUS"}, count("BATTERY_STATUS")(1))[-1].battery_remaining == 100
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_prearm_checks_as_arducopter(port, vehicle, gcs, until):
    """Pre-arm bit unhealthy and EKF flags 0xa7 until prearm_delay_s after the fix (then 0x33f);
    an ARM before that is refused with a PreArm STATUSTEXT, as SITL does."""
    link = gcs(port)
    emu = vehicle(port, gps_fix_delay_s=0.0, ekf_settle_s=0.0, prearm_delay_s=3.0)
    assert link.wait_heartbeat(3)
    link.request_streams()
    assert until(lambda: link.telemetry().ekf_flags is not None and link.telemetry().prearm_ok is not None, 5.0)
    tel = link.telemetry()
    assert tel.ekf_flags == 0xA7 and tel.prearm_ok is False and tel.position_valid and not tel.ready_to_arm
    with link.subscribe({"STATUSTEXT"}) as sub:
        with pytest.raises(CommandError, match="MAV_RESULT_FAILED"):
            send_command(link, mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
        assert sub.get(1.0).text.startswith("PreArm:")
    assert emu.arm_refusals == 1
    assert until(lambda: link.telemetry().ready_to_arm, 10.0)
    assert link.telemetry().ekf_flags == 0x33F


def test_mission_download_and_legacy_requests_by_default(port, vehicle, gcs, route):
    """ArduPilot flavour: uploads driven by the legacy MISSION_REQUEST; item 0 comes back as home."""
    from uav_fleet_planner.mavlink.mission import build_mission
    from uav_fleet_planner.mavlink.protocol import download_mission, upload_mission

    emu = vehicle(port, home_alt=584.0)
    link = gcs(port)
    assert link.wait_heartbeat(3)
    with link.subscribe({"MISSION_REQUEST", "MISSION_REQUEST_INT"}) as sub:
        upload_mission(link, build_mission(route()).items)
        kinds = set()
        while (m := sub.get(0.0)) is not None:
            kinds.add(m.get_type())
    assert kinds == {"MISSION_REQUEST"}
    got = download_mission(link)
    assert len(got) == len(emu.mission) == 6
    assert (got[0].frame, got[0].alt) == (mav.MAV_FRAME_GLOBAL, pytest.approx(584.0))
    assert got[-1].command == mav.MAV_CMD_NAV_LAND
