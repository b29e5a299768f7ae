"""MavlinkBackend end to end against the emulator over loopback UDP (time-scaled flights)."""

from __future__ import annotations

import contextlib
import dataclasses
import socket
import threading
import time
from pathlib import Path

import pytest
import yaml

from uav_fleet_planner.core.vehicle import VehicleState as S
from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.testing.emulator import EmulatorConfig, VehicleEmulator

mav = mavutil.mavlink
FAST = dict(time_scale=15.0, speed_mps=10.0, climb_mps=5.0, descent_mps=5.0, battery_drain_pct_s=0.2)


def fly(b, until_states, timeout, until=lambda st: True):
    """Step ``b`` until its state is in ``until_states`` and ``until(status)`` holds (at most
    ``timeout`` s); return all statuses seen."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = b.step(time.monotonic())
        seen.append(st)
        if st.state in until_states and until(st):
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
    # GLOBAL_POSITION_INT streams at 5 Hz: the touchdown sample may arrive after the LANDED state
    at_dock = lambda st: abs(st.x) < 1.0 and abs(st.y) < 1.0 and st.z < 0.5  # noqa: E731
    last = fly(b, {S.LANDED}, 10, until=at_dock)[-1]
    assert last.state == S.LANDED and at_dock(last), last  # landed at the dock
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
    last = fly(b, {S.LOST}, 10)[-1]
    assert last.state == S.LOST and "HEARTBEAT" in last.detail
    # not collected while the link was down; LOST only once the timeout had passed
    assert last.missed[101] == "link lost: no HEARTBEAT for over 1.5 s"
    assert float(last.detail.split(" for ")[1].removesuffix(" s")) >= 1.5, last.detail  # shown to 0.1 s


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
        assert until(lambda: emu.received.get("COMMAND_LONG") == 5, 2.0)  # the 4 stream requests + EKF
        assert b.step(0.0).state == S.IDLE
    finally:
        b.close()
        emu.stop()


def test_fleet_sitl_parameters():
    """One proxy per UAV of the SITL scenario, instance i on TCP 5760 + 10 i with system id i + 1."""
    from uav_fleet_planner.core.scenario import load_scenario

    root = Path(__file__).parents[2]
    doc = yaml.safe_load((root / "config" / "fleet_sitl.yaml").read_text())
    scenario = load_scenario(root / doc["/**"]["ros__parameters"]["scenario_file"])
    proxies = sorted(k for k in doc if k.endswith("/uav_proxy"))
    assert proxies == [f"/{u.id}/uav_proxy" for u in scenario.uavs]
    for i, u in enumerate(scenario.uavs):
        p = doc[f"/{u.id}/uav_proxy"]["ros__parameters"]
        assert p["uav_id"] == u.id and p["backend"] == "mavlink" and p["autopilot"] == "ardupilot"
        assert p["connection"] == f"tcp:127.0.0.1:{5760 + 10 * i}" and p["target_system"] == i + 1
        assert p["battery_capacity_s"] == u.endurance_s


def test_states_follow_the_vehicle_and_arming_waits_for_prearm(port, vehicle, backend, route):
    """IDLE until armed (no ARM refused: it waits for the pre-arm bit and the EKF), never
    TAKING_OFF after the take-off item, even when MISSION_CURRENT resets to 1 at touchdown."""
    b = backend(port)
    emu = vehicle(port, prearm_delay_s=1.5, **FAST)
    b.load_route(route(hover_s=2.0), 0.0)
    b.start(0.0)
    seen = []
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        st = b.step(0.0)
        seen.append((st.state, emu.armed, st.detail))
        if st.state in (S.LANDED, S.FAILED):
            break
        time.sleep(0.02)
    assert seen[-1][0] == S.LANDED, seen[-1]
    assert emu.arm_refusals == 0 and emu.received["COMMAND_LONG"] < 15
    assert any(s == S.IDLE and "pre-arm" in d for s, _, d in seen)
    first_takeoff = next(i for i, (s, _, _) in enumerate(seen) if s == S.TAKING_OFF)
    assert all(armed for _, armed, _ in seen[first_takeoff:first_takeoff + 5])  # armed before TAKING_OFF
    states = [s for s, _, _ in seen]
    first_en_route = states.index(S.EN_ROUTE)
    assert S.TAKING_OFF not in states[first_en_route:]
    assert emu.current == 1  # the vehicle did reset MISSION_CURRENT at touchdown


def test_holds_rounded_up_and_mission_verified(port, vehicle, backend, route):
    """A 2.3 s hover goes up as a 3 s hold (ArduPilot keeps whole seconds); the upload is read back."""
    b = backend(port)
    emu = vehicle(port, **FAST)
    b.load_route(route(hover_s=2.3), 0.0)
    assert fly(b, {S.FAILED}, 2.0)[-1].state == S.IDLE
    assert [it.param1 for it in emu.mission[2:5]] == [3.0, 3.0, 3.0]
    assert emu.received.get("MISSION_REQUEST_LIST", 0) == 1  # downloaded once to compare


def test_unrounded_hold_is_a_verification_failure(port, vehicle, gcs, route):
    """The download comparison catches what the vehicle changed: a 2.5 s hold stored as 2 s."""
    from uav_fleet_planner.mavlink.mission import build_mission, mission_differences
    from uav_fleet_planner.mavlink.protocol import download_mission, upload_mission

    vehicle(port, **FAST)
    link = gcs(port)
    assert link.wait_heartbeat(3.0)
    plan = build_mission(route(hover_s=3.0))
    raw = [it if it.seq != 2 else dataclasses.replace(it, param1=2.5) for it in plan.items]
    upload_mission(link, raw)
    got = download_mission(link)
    assert got[0].frame == mav.MAV_FRAME_GLOBAL and got[2].param1 == 2.0  # home at 0, hold truncated
    assert mission_differences(plan, got) == ["item 2: hold 2 s, planned 3 s"]
    upload_mission(link, plan.items)
    assert mission_differences(plan, download_mission(link)) == []


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_in_flight_replan_holds_position_during_the_upload(port, vehicle, backend, route, autopilot):
    """No mission item is written while the vehicle flies AUTO: it holds in GUIDED (PX4:
    AUTO.LOITER) meanwhile, then resumes the new mission."""
    b = backend(port, autopilot=autopilot)
    emu = vehicle(port, autopilot=autopilot, **FAST)
    written_in_auto = []
    store = emu._store_item
    emu._store_item = lambda msg: (written_in_auto.append(msg.seq) if emu.mode == "AUTO" and emu.armed else None,
                                   store(msg))
    b.load_route(route(hover_s=20.0), 0.0)
    b.start(0.0)
    assert fly(b, {S.COLLECTING, S.FAILED}, 20)[-1].state == S.COLLECTING
    b.load_route(route(points=((-30.0, 10.0),), hover_s=2.0, plan_id=2, first_sensor=200), 1.0)
    last = fly(b, {S.LANDED, S.FAILED}, 30)[-1]
    assert last.state == S.LANDED, last.detail
    assert written_in_auto == [] and 200 in last.collected


def test_vehicle_that_never_answers_is_lost(backend):
    """Nothing on the port: LOST (the coordinator drops it) after connect_timeout_s, not IDLE forever."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        tcp_port = s.getsockname()[1]
    b = MavlinkBackend("uav_1", f"tcp:127.0.0.1:{tcp_port}", connect_timeout_s=1.5)
    try:
        last = fly(b, {S.LOST, S.FAILED}, 6.0)[-1]
        assert last.state == S.LOST and f"no vehicle at tcp:127.0.0.1:{tcp_port}" in last.detail
    finally:
        b.close()


class TcpRelay:
    """A TCP radio link between the backend and a ``tcpin:`` emulator that the test can cut."""

    def __init__(self, vehicle_port: int):
        self.vehicle_port = vehicle_port
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.up = threading.Event()
        self.up.set()
        self._socks: list[socket.socket] = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self.server.accept()
            except OSError:
                return
            if not self.up.is_set():
                client.close()
                continue
            vehicle = socket.create_connection(("127.0.0.1", self.vehicle_port))
            self._socks += [client, vehicle]
            for a, b in ((client, vehicle), (vehicle, client)):
                threading.Thread(target=self._pump, args=(a, b), daemon=True).start()

    @staticmethod
    def _pump(a: socket.socket, b: socket.socket) -> None:
        try:
            while data := a.recv(4096):
                b.sendall(data)
        except OSError:
            pass
        for s in (a, b):
            s.close()

    def cut(self) -> None:
        """Break the connection and refuse new ones until :meth:`heal`."""
        self.up.clear()
        for s in self._socks:
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)
        self._socks.clear()

    def heal(self) -> None:
        self.up.set()

    def close(self) -> None:
        self.cut()
        self.server.close()


def test_tcp_link_dropping_while_arming_gives_lost_then_recovers(backend, route):
    """The TCP link breaks during the start sequence: LOST, never an AttributeError; when it
    is back the backend reconnects, arms and flies; close() is clean throughout."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        tcp_port = s.getsockname()[1]
    emu = VehicleEmulator(EmulatorConfig(f"tcpin:127.0.0.1:{tcp_port}", gps_fix_delay_s=0.2, prearm_delay_s=3.0,
                                         **FAST)).start()
    relay = TcpRelay(tcp_port)
    b = MavlinkBackend("uav_1", f"tcp:127.0.0.1:{relay.port}", heartbeat_timeout_s=1.5)
    try:
        b.load_route(route(hover_s=1.0), 0.0)
        b.start(0.0)
        assert "pre-arm" in fly(b, {S.FAILED}, 1.5)[-1].detail
        relay.cut()
        lost = fly(b, {S.LOST, S.FAILED}, 5.0)[-1]
        assert lost.state == S.LOST and "HEARTBEAT" in lost.detail, lost.detail
        relay.heal()
        last = fly(b, {S.LANDED, S.FAILED}, 30.0)[-1]
        assert last.state == S.LANDED, last.detail
        assert b.link.reconnects >= 1 and sorted(last.collected) == [100, 101, 102]
    finally:
        b.close()
        relay.close()
        emu.stop()


def test_restarted_backend_reattaches_without_uploading(port, vehicle, backend, route):
    """A second backend given the same route while the vehicle flies it downloads the mission,
    finds it equal and uploads nothing; it follows MISSION_CURRENT to the landing."""
    r = route(hover_s=15.0)
    emu = vehicle(port, **FAST)
    first = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}")
    first.load_route(r, 0.0)
    first.start(0.0)
    assert fly(first, {S.COLLECTING, S.FAILED}, 20)[-1].state == S.COLLECTING
    first.close()
    counts = emu.received.get("MISSION_COUNT")
    b = backend(port)
    b.load_route(r, 0.0)
    b.start(0.0)
    seen = fly(b, {S.LANDED, S.FAILED}, 30)
    assert seen[-1].state == S.LANDED, seen[-1].detail
    assert emu.received.get("MISSION_COUNT") == counts  # nothing uploaded again
    assert S.TAKING_OFF not in [s.state for s in seen] and sorted(seen[-1].collected) == [100, 101, 102]
