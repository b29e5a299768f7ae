"""MavlinkBackend end to end against the emulator over loopback UDP (time-scaled flights)."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest
import yaml

from uav_fleet_planner.core.vehicle import VehicleState as S
from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.emulator import EmulatorConfig, VehicleEmulator

mav = mavutil.mavlink
FAST = dict(time_scale=15.0, speed_mps=10.0, climb_mps=5.0, descent_mps=5.0, battery_drain_pct_s=0.2)


@pytest.fixture
def backend():
    made = []

    def make(port: int, **kw) -> MavlinkBackend:
        kw.setdefault("heartbeat_timeout_s", 2.5)
        b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", **kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()


def fly(b, until_states, timeout):
    """Step ``b`` until its state is in ``until_states``; return all statuses seen."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = b.step(time.monotonic())
        seen.append(st)
        if st.state in until_states:
            break
        time.sleep(0.02)
    return seen


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_fly_route_and_land(port, vehicle, backend, route, autopilot):
    b = backend(port, autopilot=autopilot)
    emu = vehicle(port, autopilot=autopilot, **FAST)
    r = route(hover_s=6.0)  # 0.4 s of wall time: several 5 Hz position samples while collecting
    b.load_route(r, 0.0)
    assert b.step(0.0).state == S.IDLE
    b.start(0.0)
    seen = fly(b, {S.LANDED, S.FAILED, S.LOST}, 30)
    last = seen[-1]
    assert last.state == S.LANDED, last.detail
    states = [s.state for s in seen]
    order = [S.TAKING_OFF, S.EN_ROUTE, S.COLLECTING, S.RETURNING, S.LANDED]
    assert [st for st in dict.fromkeys(states) if st in order] == order
    assert sorted(last.collected) == [100, 101, 102] and not last.missed
    time.sleep(0.5)  # GLOBAL_POSITION_INT streams at 5 Hz; let the touchdown sample arrive
    last = b.step(time.monotonic())
    assert last.state == S.LANDED
    assert abs(last.x) < 1.0 and abs(last.y) < 1.0 and last.z < 0.5  # landed at the dock
    assert 0 < last.battery_pct < 100 and last.battery_s == pytest.approx(last.battery_pct / 100 * 1200)
    # while collecting at waypoint 1 the reported position was near it
    at1 = [s for s in seen if s.state == S.COLLECTING and s.current_waypoint == 1]
    assert at1 and all(abs(s.x - 40) < 3.5 and abs(s.y - 30) < 3.5 for s in at1)
    # 4 stream requests, then GUIDED/arm/MISSION_START (ArduPilot) or arm/AUTO.MISSION (PX4)
    assert emu.received.get("COMMAND_LONG", 0) >= 4 + (3 if autopilot == "ardupilot" else 2)


def test_arming_denial_fails_with_result_name(port, vehicle, backend, route):
    b = backend(port)
    vehicle(port, deny_arming=True, **FAST)
    b.load_route(route(), 0.0)
    b.start(0.0)
    last = fly(b, {S.FAILED, S.LANDED}, 15)[-1]
    assert last.state == S.FAILED
    assert "MAV_CMD_COMPONENT_ARM_DISARM" in last.detail and "MAV_RESULT_DENIED" in last.detail
    assert sorted(last.missed) == [100, 101, 102]


def test_mission_nack_fails_with_result_name(port, vehicle, backend, route):
    b = backend(port)
    vehicle(port, mission_result=mav.MAV_MISSION_NO_SPACE, **FAST)
    b.load_route(route(), 0.0)
    last = fly(b, {S.FAILED}, 10)[-1]
    assert last.state == S.FAILED and "MAV_MISSION_NO_SPACE" in last.detail


def test_heartbeat_loss_reports_lost(port, vehicle, backend, route):
    b = backend(port, heartbeat_timeout_s=1.5)
    emu = vehicle(port, **FAST)
    b.load_route(route(hover_s=30.0), 0.0)
    b.start(0.0)
    assert fly(b, {S.COLLECTING, S.FAILED}, 20)[-1].state == S.COLLECTING
    emu.stop()
    t0 = time.monotonic()
    last = fly(b, {S.LOST}, 5)[-1]
    assert last.state == S.LOST and "HEARTBEAT" in last.detail
    # timeout 1.5 s after the last HEARTBEAT, which came at most 1 s (its period) before the stop
    assert 0.4 < time.monotonic() - t0 < 2.0
    assert 101 in last.missed  # not collected while the link was down


def test_new_route_in_flight_reuploads_and_sets_current(port, vehicle, backend, route):
    b = backend(port)
    emu = vehicle(port, **FAST)
    b.load_route(route(hover_s=20.0), 0.0)
    b.start(0.0)
    assert fly(b, {S.COLLECTING, S.FAILED}, 20)[-1].state == S.COLLECTING  # at waypoint 0 (40, 0)
    second = route(points=((-30.0, 10.0), (-30.0, -20.0)), hover_s=6.0, plan_id=2, first_sensor=200)
    b.load_route(second, 1.0)
    seen = fly(b, {S.LANDED, S.FAILED}, 30)
    last = seen[-1]
    assert last.state == S.LANDED, last.detail
    assert len(emu.mission) == 1 + 1 + 2 + 1  # home, takeoff, 2 waypoints, land
    assert 2 in emu.reached[emu.reached.index(1) + 1:]  # flew the new first waypoint after take-off
    assert {200, 201} <= set(last.collected) and 101 not in last.collected
    assert any(s.state == S.COLLECTING and abs(s.x + 30) < 3.5 and abs(s.y - 10) < 3.5 for s in seen)


def test_return_to_dock_abandons_route(port, vehicle, backend, route):
    b = backend(port)
    emu = vehicle(port, **FAST)
    b.load_route(route(hover_s=20.0), 0.0)
    b.start(0.0)
    assert fly(b, {S.COLLECTING, S.FAILED}, 20)[-1].state == S.COLLECTING
    b.return_to_dock(1.0, "battery reserve reached")
    seen = fly(b, {S.LANDED, S.FAILED}, 30)
    assert S.RETURNING in [s.state for s in seen] and seen[-1].state == S.LANDED
    assert emu.mode == "RTL" and abs(emu.e) < 0.1 and abs(emu.n) < 0.1
    # still hovering at waypoint 0 when called back: its sensor is missed too
    assert seen[-1].missed == {sid: "battery reserve reached" for sid in (100, 101, 102)}
    assert seen[-1].collected == []


def test_flight_with_packet_drop(port, vehicle, backend, route):
    b = backend(port, heartbeat_timeout_s=5.0, command_timeout_s=0.5, command_retries=5, mission_timeout_s=0.5)
    emu = vehicle(port, drop_rate=0.2, seed=11, **FAST)
    b.load_route(route(hover_s=1.0), 0.0)
    b.start(0.0)
    last = fly(b, {S.LANDED, S.FAILED}, 40)[-1]
    assert last.state == S.LANDED, last.detail
    assert sorted(last.collected) == [100, 101, 102] and emu.dropped > 20


def test_tcp_client_as_for_ardupilot_sitl(backend, until):
    """``tcp:`` as in config/fleet_sitl.yaml: the vehicle listens, the backend connects."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        tcp_port = s.getsockname()[1]
    emu = VehicleEmulator(EmulatorConfig(f"tcpin:127.0.0.1:{tcp_port}", gps_fix_delay_s=0.0)).start()
    b = MavlinkBackend("uav_1", f"tcp:127.0.0.1:{tcp_port}")
    try:
        assert until(lambda: b.link is not None and b.link.telemetry().position_valid, 5.0)
        assert until(lambda: emu.received.get("COMMAND_LONG") == 4, 2.0)  # the 4 stream requests
        assert b.step(0.0).state == S.IDLE
    finally:
        b.close()
        emu.stop()


def test_fleet_sitl_parameters():
    doc = yaml.safe_load((Path(__file__).parents[2] / "config" / "fleet_sitl.yaml").read_text())
    assert sorted(doc) == [f"/uav_{i}/uav_proxy" for i in range(1, 5)]
    for i in range(4):
        p = doc[f"/uav_{i + 1}/uav_proxy"]["ros__parameters"]
        assert p["uav_id"] == f"uav_{i + 1}" and p["backend"] == "mavlink" and p["autopilot"] == "ardupilot"
        assert p["connection"] == f"tcp:127.0.0.1:{5760 + 10 * i}" and p["target_system"] == i + 1
