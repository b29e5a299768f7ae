"""The MAVLink acceptance end to end: planner, coordinator and 2 uav_proxy nodes (backend
mavlink), each proxy against its own emulated autopilot over real UDP sockets on loopback.

Wall clock throughout (no /clock): the emulators fly time-scaled, the nodes run on ROS time.
"""

from __future__ import annotations

import dataclasses
import json
import math
import socket
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter, parameter_dict_from_yaml_file

from uav_fleet_msgs.msg import CampaignStatus, MissionProgress, SensorData, SensorState, UavStatus
from uav_fleet_planner.backends.mavlink import STALL_REASON
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.demo import MissionRecorder
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.testing.emulator import EmulatorConfig, VehicleEmulator
from uav_fleet_planner.mavlink.export import write_route_files
from uav_fleet_planner.mavlink.mission import hold_s
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

mav = mavutil.mavlink
ROOT = Path(__file__).resolve().parents[2]
SCENARIO_FILE = str(Path(__file__).parent / "fixtures" / "mavlink_scenario.yaml")
SCENARIO = load_scenario(SCENARIO_FILE)
FLEET_SITL = ROOT / "config" / "fleet_sitl.yaml"
FLEET_SITL_CAMPAIGN = ROOT / "config" / "fleet_sitl_campaign.yaml"
#: Emulator settings shared by every test: a quick GPS fix, 4 Hz HEARTBEAT (the backend confirms
#: modes by HEARTBEAT, and the LOST test's timeout is then 8 periods), the battery emptying in
#: the scenario's endurance (simulated time).
EMU = dict(speed_mps=10.0, climb_mps=5.0, descent_mps=5.0, gps_fix_delay_s=0.3, ekf_settle_s=0.2,
           heartbeat_hz=4.0, battery_drain_pct_s=100.0 / SCENARIO.uavs[0].endurance_s)
MISSION_TIMEOUT_S = 60.0  # wall; a mission here takes 5-20 s


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Fleet:
    """The graph of one test: emulators, planner, proxies, coordinator and a recorder."""

    def __init__(self, ros_graph, emulators: dict[str, dict], heartbeat_timeout_s: float = 3.0,
                 proxy_params: dict | None = None, planner_params: dict | None = None,
                 scenario_file: str = SCENARIO_FILE) -> None:
        self.graph = ros_graph
        ctx = ros_graph.context
        common = [Parameter("scenario_file", value=scenario_file)]  # SCENARIO's UAVs and dock
        self.uav_ids = [u.id for u in SCENARIO.uavs]
        self.recorder = ros_graph.add(MissionRecorder(self.uav_ids, context=ctx))
        self.states: dict[str, list[tuple[int, str]]] = {u: [] for u in self.uav_ids}
        for uav_id in self.uav_ids:
            self.recorder.create_subscription(UavStatus, itf.uav_topic(uav_id, "status"), self._on_status, itf.STREAM)
        self.data: dict[str, list[SensorData]] = {u: [] for u in self.uav_ids}
        for uav_id in self.uav_ids:
            self.recorder.create_subscription(SensorData, itf.uav_topic(uav_id, "sensor_data"),
                                              self.data[uav_id].append, itf.STREAM)
        self.progress: list[MissionProgress] = []
        self.recorder.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.progress.append, itf.LATCHED)
        self.emulators: dict[str, VehicleEmulator] = {}
        self.autopilot: dict[str, str] = {}
        self.proxies: dict[str, UavProxyNode] = {}
        self.proxy_params: dict[str, list[Parameter]] = {}
        dock_lat, dock_lon = SCENARIO.to_geodetic(SCENARIO.dock_x, SCENARIO.dock_y)
        for sysid, uav in enumerate(SCENARIO.uavs, start=1):
            cfg = {**EMU, **emulators[uav.id]}
            connect_timeout = cfg.pop("connect_timeout_s", 60.0)
            self.autopilot[uav.id] = cfg.get("autopilot", "ardupilot")
            port = free_udp_port()
            self.proxy_params[uav.id] = [
                *common, Parameter("uav_id", value=uav.id), Parameter("backend", value="mavlink"),
                Parameter("connect_timeout_s", value=float(connect_timeout)),
                Parameter("connection", value=f"udpin:127.0.0.1:{port}"), Parameter("target_system", value=sysid),
                Parameter("autopilot", value=self.autopilot[uav.id]),
                Parameter("heartbeat_timeout_s", value=float(heartbeat_timeout_s)),
                Parameter("status_rate_hz", value=20.0),
                *(Parameter(k, value=v) for k, v in (proxy_params or {}).items())]
            self.proxies[uav.id] = ros_graph.add(UavProxyNode(context=ctx, namespace=uav.id,
                                                              parameter_overrides=self.proxy_params[uav.id]))
            start_lat, start_lon = SCENARIO.to_geodetic(uav.start_x, uav.start_y)
            assert (start_lat, start_lon) == (dock_lat, dock_lon)  # home = start = dock in this scenario
            if cfg.pop("absent", False):
                continue  # a vehicle that never comes up
            self.emulators[uav.id] = VehicleEmulator(EmulatorConfig(
                f"udpout:127.0.0.1:{port}", system_id=sysid, home_lat=start_lat, home_lon=start_lon,
                home_alt=SCENARIO.origin_alt, **cfg)).start()
        self.coordinator = ros_graph.add(CoordinatorNode(context=ctx, parameter_overrides=[
            *common, Parameter("status_timeout_s", value=5.0)]))
        self.planner = ros_graph.add(PlannerNode(context=ctx, parameter_overrides=[
            *common, Parameter("time_limit_s", value=0.5), Parameter("replan_time_limit_s", value=0.5),
            *(Parameter(k, value=v) for k, v in (planner_params or {}).items())]))
        if self.planner.has_parameter("replan_margin_s"):
            # battery held back for the flight during a re-plan, in ROS (= wall) seconds: the emulators
            # fly 4-10x faster, so a few wall seconds of flight; the default is sized for 1x
            self.planner.set_parameters([Parameter("replan_margin_s", value=10.0)])
        self.t0 = time.monotonic()

    def _on_status(self, msg: UavStatus) -> None:
        seen = self.states[msg.uav_id]
        if not seen or seen[-1][0] != msg.state:
            seen.append((msg.state, msg.detail))

    def saw(self, uav_id: str, state: int) -> bool:
        return any(s == state for s, _ in self.states[uav_id])

    def fly(self, timeout: float = MISSION_TIMEOUT_S) -> float:
        """Spin until the coordinator declares the mission finished; the wall time it took."""
        assert self.graph.spin_until(lambda: self.recorder.finished, timeout), \
            f"mission not finished: {self.states}"
        return time.monotonic() - self.t0

    def restart_proxy(self, uav_id: str) -> None:
        """Destroy the proxy of ``uav_id`` and start it again (same parameters and state folder)."""
        self.graph.remove(self.proxies[uav_id])
        self.proxies[uav_id] = self.graph.add(UavProxyNode(context=self.graph.context, namespace=uav_id,
                                                           parameter_overrides=self.proxy_params[uav_id]))

    def route(self, plan_id: int, uav_id: str):
        plan = next(p for p in self.recorder.plans if p.plan_id == plan_id)
        return next(r for r in plan.routes if r.uav_id == uav_id)

    def close(self) -> None:
        for emu in self.emulators.values():
            emu.stop()


@pytest.fixture
def fleet(ros_graph):
    made: list[Fleet] = []

    def make(emulators: dict[str, dict], **kw) -> Fleet:
        made.append(Fleet(ros_graph, emulators, **kw))
        return made[-1]

    yield make
    for f in made:
        f.close()


# -- checks ---------------------------------------------------------------------------------------

def no_sensor_lost(progress: MissionProgress) -> None:
    assert progress.finished and progress.pending == 0 and progress.assigned == 0, progress
    assert progress.collected + progress.abandoned == progress.total == len(SCENARIO.sensors)
    for row in progress.sensors:
        assert row.state in (SensorState.COLLECTED, SensorState.ABANDONED), row
        if row.state == SensorState.ABANDONED:
            assert row.reason, f"sensor {row.sensor_id} abandoned without a reason"


def landed_at_dock(f: Fleet, uav_id: str) -> None:
    s = f.recorder.latest[uav_id]
    assert s.state == UavStatus.LANDED, (uav_id, s.state, s.detail)
    emu = f.emulators[uav_id]
    assert not emu.armed and emu.u == 0.0 and math.hypot(emu.e, emu.n) < 0.5, (emu.e, emu.n, emu.u)
    # the touchdown position is in the status stream within a few 5 Hz GLOBAL_POSITION_INT samples
    assert f.graph.spin_until(lambda: math.hypot(f.recorder.latest[uav_id].pose.position.x - SCENARIO.dock_x,
                                                 f.recorder.latest[uav_id].pose.position.y - SCENARIO.dock_y) < 1.0,
                              5.0), f.recorder.latest[uav_id].pose
    reserve = SCENARIO.uav(uav_id).reserve_s
    assert reserve < f.recorder.latest[uav_id].battery_s < SCENARIO.uav(uav_id).endurance_s


def waypoint_items(f: Fleet, uav_id: str) -> list:
    return [it for it in f.emulators[uav_id].mission if it.command == mav.MAV_CMD_NAV_WAYPOINT and it.seq > 0]


def mission_matches_route(f: Fleet, uav_id: str, route) -> None:
    """The emulator holds ``route`` as uploaded: (home), take-off, a waypoint per stop with its hover, land."""
    emu = f.emulators[uav_id]
    home = 1 if f.autopilot[uav_id] == "ardupilot" else 0
    assert len(emu.mission) == home + 1 + len(route.waypoints) + 1
    assert emu.mission[home].command == mav.MAV_CMD_NAV_TAKEOFF and emu.mission[-1].command == mav.MAV_CMD_NAV_LAND
    items = waypoint_items(f, uav_id)
    assert [(it.x, it.y) for it in items] == [(round(w.latitude * 1e7), round(w.longitude * 1e7))
                                              for w in route.waypoints]
    assert [it.param1 for it in items] == [hold_s(w.departure_s - w.arrival_s) for w in route.waypoints]


# -- tests ----------------------------------------------------------------------------------------

def test_two_vehicles_fly_the_plan_over_mavlink_and_land(fleet, tmp_path) -> None:
    """Routes go up by the mission protocol, ArduPilot and PX4 emulators fly them, every sensor ends read."""
    f = fleet({"uav_1": dict(autopilot="ardupilot", time_scale=10.0), "uav_2": dict(autopilot="px4", time_scale=10.0)})
    wall = f.fly()
    assert [p.plan_id for p in f.recorder.plans] == [0], "no re-plan expected without faults"
    final = f.recorder.progress
    no_sensor_lost(final)
    assert final.collected == len(SCENARIO.sensors) and not final.dropped_uavs
    for uav_id in f.uav_ids:
        route = f.route(0, uav_id)
        assert route.waypoints, f"the plan leaves {uav_id} on the ground"
        mission_matches_route(f, uav_id, route)
        emu = f.emulators[uav_id]
        # every item from take-off to land reported reached, in order
        first = 1 if f.autopilot[uav_id] == "ardupilot" else 0
        assert emu.reached == list(range(first, len(emu.mission) - 1)), emu.reached  # none for NAV_LAND
        landed_at_dock(f, uav_id)
        planned = sorted(s for w in route.waypoints for s in w.sensor_ids)
        assert sorted(f.recorder.latest[uav_id].sensors_collected) == planned
        assert f.graph.spin_until(lambda: len(f.data[uav_id]) >= len(planned), 5.0)
        assert sorted((d.sensor_id, d.ok, d.data_bytes) for d in f.data[uav_id]) == \
            [(sid, True, 3000) for sid in planned]
        states = [s for s, _ in f.states[uav_id]]
        order = [UavStatus.TAKING_OFF, UavStatus.EN_ROUTE, UavStatus.COLLECTING, UavStatus.RETURNING,
                 UavStatus.LANDED]
        assert [s for s in dict.fromkeys(states) if s in order] == order, states
        # the QGC export of the same route holds the items the vehicle got (without ArduPilot's home)
        plan_path, wpl_path = write_route_files(itf.flight_route(route, altitude_m=SCENARIO.uav(uav_id).altitude_m),
                                                tmp_path, f.autopilot[uav_id])
        qgc = json.loads(plan_path.read_text())["mission"]["items"]
        assert [(i["command"], i["params"][0]) for i in qgc] == \
            [(it.command, pytest.approx(it.param1)) for it in emu.mission[first:]]
        assert len(wpl_path.read_text().splitlines()) == 1 + 1 + len(emu.mission[first:])
    reads_as_the_vehicles_hovered(f)
    print(f"\nMAVLink mission, 2 emulators at time scale 10: finished in {wall:.1f} s wall")


#: how far (s of the node clock) a ledger read may lie from the vehicle's hover end: the vehicle
#: time of MISSION_ITEM_REACHED is that of the GLOBAL_POSITION_INT (5 Hz) before it
READ_TOLERANCE_S = 0.3


def reads_as_the_vehicles_hovered(f: Fleet) -> None:
    """Every sensor's read time in the ledger (and its bytes) is its vehicle's hover as the
    emulator flew it: the end of the hold at its waypoint, on the nodes' clock (ROS time = epoch)."""
    epoch = time.time() - time.monotonic()
    rows = {r.sensor_id: r for r in f.recorder.progress.sensors}
    for uav_id, emu in f.emulators.items():
        first_wp = 2 if f.autopilot[uav_id] == "ardupilot" else 1  # after (home and) the take-off
        ends = {seq: end for seq, _, end in emu.hovers}
        for i, w in enumerate(f.route(0, uav_id).waypoints):
            for sid in w.sensor_ids:
                row = rows[sid]
                assert row.state == SensorState.COLLECTED and row.uav_id == uav_id and row.data_bytes == 3000, row
                assert row.read_s == pytest.approx(epoch + emu.monotonic_of(ends[first_wp + i]),
                                                   abs=READ_TOLERANCE_S), (uav_id, sid, row.read_s)


def test_heartbeat_loss_drops_the_vehicle_and_the_survivor_flies_the_replan(fleet) -> None:
    """An emulator dies mid-mission: LOST, dropped, plan 1 hands its unread sensors to the survivor."""
    f = fleet({"uav_1": dict(autopilot="ardupilot", time_scale=5.0), "uav_2": dict(autopilot="px4", time_scale=10.0)},
              heartbeat_timeout_s=2.0)
    victim, survivor = "uav_2", "uav_1"
    assert f.graph.spin_until(lambda: victim in f.recorder.latest and
                              len(f.recorder.latest[victim].sensors_collected) >= 1, 30), f.states
    assert f.recorder.latest[survivor].state in (UavStatus.EN_ROUTE, UavStatus.COLLECTING), f.states[survivor]
    f.emulators[victim].stop()
    stopped = time.monotonic()
    assert f.graph.spin_until(lambda: f.saw(victim, UavStatus.LOST), 10), f.states[victim]
    lost_after = time.monotonic() - stopped
    assert f.graph.spin_until(lambda: any(p.plan_id == 1 for p in f.recorder.plans), 10), "no re-plan"
    replan_after = time.monotonic() - stopped
    wall = f.fly()

    lost_detail = next(d for s, d in f.states[victim] if s == UavStatus.LOST)
    assert "HEARTBEAT" in lost_detail
    assert f.recorder.progress.dropped_uavs == [victim]
    assert any(p.dropped_uavs == [victim] and p.plan_id == 1 for p in f.progress)
    plan1 = f.planner.plans[1]
    assert plan1.plan_id == 1 and not plan1.uav(victim).alive and plan1.uav(survivor).alive
    assert not f.route(1, victim).waypoints
    rows = {r.sensor_id: r for r in f.recorder.progress.sensors}
    victim_read = {sid for sid, r in rows.items() if r.state == SensorState.COLLECTED and r.uav_id == victim}
    assert victim_read, "the victim collected a sensor before it died"
    orphans = {s for w in f.route(0, victim).waypoints for s in w.sensor_ids} - victim_read
    assert orphans, "the victim should leave sensors unread"
    new_route = f.route(1, survivor)
    taken = {s for w in new_route.waypoints for s in w.sensor_ids}
    assert orphans <= taken | set(plan1.abandoned)
    for sid in orphans & taken:
        assert rows[sid].state == SensorState.COLLECTED and rows[sid].uav_id == survivor, rows[sid]
    for sid in orphans - taken:
        assert rows[sid].state == SensorState.ABANDONED and rows[sid].reason, rows[sid]
    # the survivor's emulator got plan 1 by the mission protocol and flew it to the end
    assert f.emulators[survivor].received.get("MISSION_COUNT", 0) >= 2
    mission_matches_route(f, survivor, new_route)
    seqs = list(range(2, len(f.emulators[survivor].mission) - 1))  # home 0, take-off 1; none for NAV_LAND
    assert f.emulators[survivor].reached[-len(seqs):] == seqs, f.emulators[survivor].reached
    landed_at_dock(f, survivor)
    no_sensor_lost(f.recorder.progress)
    # each unread sensor of the victim is reported "not read" once, for the lost link, not at every
    # status period; its empty plan-1 route is not sent to the lost vehicle (no upload timeout follows)
    not_read = [(d.sensor_id, d.reason) for d in f.data[victim] if not d.ok]
    assert {sid for sid, _ in not_read} == orphans and len(not_read) == len(orphans)
    assert all("HEARTBEAT" in r for _, r in not_read), not_read
    assert not any(s == UavStatus.FAILED for s, _ in f.states[victim])
    print(f"\nheartbeat loss: LOST {lost_after:.2f} s after the emulator stopped (timeout 2 s), plan 1 "
          f"{replan_after:.2f} s after; {len(orphans & taken)}/{len(orphans)} orphans re-assigned; "
          f"mission finished in {wall:.1f} s wall")


def test_mission_nack_fails_the_vehicle_and_the_coordinator_drops_it(fleet) -> None:
    """MAV_MISSION_NO_SPACE on upload: the proxy reports FAILED naming it, the coordinator re-plans."""
    f = fleet({"uav_1": dict(autopilot="ardupilot", time_scale=10.0),
               "uav_2": dict(autopilot="ardupilot", time_scale=10.0, mission_result=mav.MAV_MISSION_NO_SPACE)})
    wall = f.fly()
    failed = [d for s, d in f.states["uav_2"] if s == UavStatus.FAILED]
    assert failed and "MAV_MISSION_NO_SPACE" in failed[0], f.states["uav_2"]
    final = f.recorder.progress
    assert final.dropped_uavs == ["uav_2"]
    assert any(p.plan_id == 1 for p in f.recorder.plans)
    emu = f.emulators["uav_2"]
    assert emu.mission == [] and not emu.armed and emu.u == 0.0  # nothing went up, it never flew
    rows = {r.sensor_id: r for r in final.sensors}
    assert not any(r.uav_id == "uav_2" and r.state == SensorState.COLLECTED for r in rows.values())
    landed_at_dock(f, "uav_1")
    no_sensor_lost(final)
    print(f"\nmission NACK: uav_2 dropped, {final.collected}/{final.total} collected by uav_1, "
          f"finished in {wall:.1f} s wall")


# -- config/fleet_sitl.yaml -----------------------------------------------------------------------

def undeclared_keys(params_file: Path, connection_override: str) -> dict[str, list[str]]:
    """Per node of ``params_file``: keys the UavProxyNode built from it (``--params-file``) does not declare."""
    doc = parameter_dict_from_yaml_file  # rclpy's own parsing of the node sections
    import yaml

    nodes = sorted(k for k in yaml.safe_load(params_file.read_text()) if k.endswith("/uav_proxy"))
    found = {}
    context = Context()
    rclpy.init(context=context, args=["--ros-args", "--params-file", str(params_file)])
    try:
        for name in nodes:
            keys = doc(str(params_file), target_nodes=[name])
            namespace, node_name = name.rsplit("/", 1)
            assert node_name == "uav_proxy", name
            node = UavProxyNode(context=context, namespace=namespace, parameter_overrides=[
                Parameter("connection", value=connection_override)])
            try:
                found[name] = sorted(k for k in keys if not node.has_parameter(k))
                # the file's values did reach the node (not only the defaults)
                for k in ("uav_id", "backend", "autopilot", "target_system"):
                    if k in keys:
                        assert node.get_parameter(k).value == Parameter.from_parameter_msg(keys[k]).value, (name, k)
            finally:
                node.destroy_node()
    finally:
        context.try_shutdown()
    return found


def closed_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_fleet_sitl_yaml_sets_only_declared_proxy_parameters(tmp_path) -> None:
    """rclpy ignores undeclared parameters silently: every key in the files must be one the proxy declares."""
    # tcp to a closed port: the backend retries in the background, nothing is contacted
    connection = f"tcp:127.0.0.1:{closed_tcp_port()}"
    for params_file in (FLEET_SITL, FLEET_SITL_CAMPAIGN):
        assert undeclared_keys(params_file, connection) == {f"/uav_{i}/uav_proxy": [] for i in range(1, 3)}
    # the check does catch a stray key
    bad = tmp_path / "bad.yaml"
    bad.write_text("/uav_1/uav_proxy:\n  ros__parameters:\n    uav_id: uav_1\n    backend: mavlink\n"
                   "    connection: udpin:127.0.0.1:1\n    battery_endurance_s: 1200.0\n")
    assert undeclared_keys(bad, connection) == {"/uav_1/uav_proxy": ["battery_endurance_s"]}


def test_restarted_proxy_reattaches_to_its_flying_vehicle(fleet) -> None:
    """A mavlink proxy restarted mid-flight (same mission store) re-attaches: it downloads the
    vehicle's mission, finds it is its route, uploads nothing, and every sensor is read once."""
    f = fleet({"uav_1": dict(time_scale=4.0), "uav_2": dict(time_scale=4.0)})
    uav = "uav_1"
    flying = (UavStatus.EN_ROUTE, UavStatus.COLLECTING)
    assert f.graph.spin_until(lambda: uav in f.recorder.latest and f.recorder.latest[uav].state in flying, 30), f.states
    uploads = f.emulators[uav].received.get("MISSION_COUNT")
    f.restart_proxy(uav)
    f.fly()
    assert f.emulators[uav].received.get("MISSION_COUNT") == uploads, "the route went up again"
    assert f.emulators[uav].received.get("MISSION_REQUEST_LIST", 0) >= 2  # verified once, re-attached once
    assert [p.plan_id for p in f.recorder.plans] == [0] and not f.recorder.progress.dropped_uavs
    no_sensor_lost(f.recorder.progress)
    assert f.recorder.progress.collected == len(SCENARIO.sensors)
    ok = [d.sensor_id for d in f.data[uav] if d.ok]
    assert sorted(ok) == sorted(s for w in f.route(0, uav).waypoints for s in w.sensor_ids)  # each once
    landed_at_dock(f, uav)


def test_a_vehicle_that_never_comes_up_is_dropped_and_the_mission_ends(fleet) -> None:
    """uav_2's autopilot never answers: LOST after connect_timeout_s, dropped, re-planned; the
    mission finishes with nothing pending (before: its sensors stayed ASSIGNED for ever)."""
    f = fleet({"uav_1": dict(time_scale=5.0), "uav_2": dict(absent=True, connect_timeout_s=3.0)})
    f.fly()
    assert f.recorder.progress.dropped_uavs == ["uav_2"]
    lost = [d for s, d in f.states["uav_2"] if s == UavStatus.LOST]
    assert lost and "no HEARTBEAT from system 2" in lost[0], f.states["uav_2"]
    assert not f.saw("uav_2", UavStatus.TAKING_OFF)
    no_sensor_lost(f.recorder.progress)
    assert f.recorder.latest["uav_1"].state == UavStatus.LANDED


# -- a proxy frozen in flight (its companion computer stalled, the autopilot flying on) --------------

def freeze_proxy_until_dropped(f: Fleet, uav_id: str, restart: bool = False) -> tuple[set[int], int]:
    """Stop running ``uav_id``'s proxy (as under SIGSTOP: its timer and callbacks stand still,
    the autopilot flies AUTO on; with ``restart``, destroy it as kill -9 does) once it has read a
    sensor, until the coordinator has dropped it, re-planned and its vehicle has passed another
    waypoint; then run it again (``restart``: a new proxy on the same mission store). Returns the
    sensors it reported read before and the number of items its vehicle had reached when stopped."""
    proxy, emu = f.proxies[uav_id], f.emulators[uav_id]
    assert f.graph.spin_until(lambda: any(d.ok for d in f.data[uav_id]), 40), f.states
    if restart:
        f.graph.remove(proxy)
    else:
        f.graph.executor.remove_node(proxy)
    read_before, reached = {d.sensor_id for d in f.data[uav_id] if d.ok}, len(emu.reached)
    assert f.graph.spin_until(lambda: uav_id in f.coordinator.dropped and f.coordinator.ledger.plan_id >= 1
                              and len(emu.reached) > reached, 30), (f.coordinator.dropped, emu.reached)
    assert emu.mode == "AUTO" and emu.armed, "the vehicle must still be flying its mission"
    if restart:
        f.proxies[uav_id] = f.graph.add(UavProxyNode(context=f.graph.context, namespace=uav_id,
                                                     parameter_overrides=f.proxy_params[uav_id]))
    else:
        f.graph.executor.add_node(proxy)
    return read_before, reached


def collected_once(f: Fleet) -> dict[int, str]:
    """Who read each sensor (sensor_data reports), asserting that no sensor was read by two UAVs."""
    by: dict[int, str] = {}
    for uav_id, data in f.data.items():
        for d in data:
            if d.ok:
                assert by.setdefault(d.sensor_id, uav_id) == uav_id, f"sensor {d.sensor_id} read by {by[d.sensor_id]} and {uav_id}"
    return by


# timing-sensitive (a few seconds of silence decide it): run after the parallel suite (`serial`)
@pytest.mark.serial
@pytest.mark.parametrize("restart", [False, True], ids=["frozen", "killed and restarted"])
def test_a_stalled_proxy_reports_no_read_on_resume_holds_the_vehicle_and_sends_it_to_the_dock(fleet, restart) -> None:
    """Issue 8: while uav_1's proxy is frozen (or dead, then restarted) its vehicle flies on past a
    waypoint, and uav_1 is dropped and re-planned. On resume the proxy notices the stall, reports
    what was passed meanwhile as not read, puts the vehicle in BRAKE, then flies its empty route
    to the dock: nothing read after the stall, no sensor read twice, none lost (before: the
    waypoints passed meanwhile were reported read)."""
    f = fleet({"uav_1": dict(time_scale=2.0), "uav_2": dict(time_scale=4.0)})
    uav, emu = "uav_1", f.emulators["uav_1"]
    read_before, reached = freeze_proxy_until_dropped(f, uav, restart)
    f.fly()
    # the mission may finish (uav_1 dropped, uav_2 landed) before uav_1 has flown its empty route home
    assert f.graph.spin_until(lambda: f.recorder.latest[uav].state == UavStatus.LANDED, 30), f.states[uav]
    assert {d.sensor_id for d in f.data[uav] if d.ok} == read_before, "uav_1 reported reads it could not make"
    passed = {s for w in f.route(0, uav).waypoints for s in w.sensor_ids} - read_before
    stalled = {d.sensor_id for d in f.data[uav] if not d.ok and d.reason == STALL_REASON}
    assert stalled and stalled <= passed, [(d.sensor_id, d.reason) for d in f.data[uav]]
    modes = emu.modes[emu.modes.index("AUTO"):]
    assert "BRAKE" in modes and "AUTO" in modes[modes.index("BRAKE"):], emu.modes  # held, then flown to the dock
    assert f.recorder.latest[uav].plan_id >= 1 and not f.route(f.recorder.latest[uav].plan_id, uav).waypoints
    mission_matches_route(f, uav, f.route(f.recorder.latest[uav].plan_id, uav))
    by = collected_once(f)
    assert {s for s, u in by.items() if u == uav} == read_before
    landed_at_dock(f, uav)
    no_sensor_lost(f.recorder.progress)
    print(f"\n{'restarted' if restart else 'frozen'} proxy: {len(emu.reached) - reached} items passed while stalled or held, "
          f"{len(stalled)} sensors reported not read ({STALL_REASON}); modes {emu.modes}")


def test_a_refused_hold_after_a_stall_fails_the_vehicle_naming_it_and_still_reads_nothing(fleet) -> None:
    """The vehicle refuses BRAKE (MAV_RESULT_DENIED) after the freeze: FAILED, the detail names
    the command, the result and the hold; still nothing read after the freeze, none lost."""
    f = fleet({"uav_1": dict(time_scale=2.0, deny_modes=("BRAKE",)), "uav_2": dict(time_scale=4.0)})
    uav = "uav_1"
    read_before, _ = freeze_proxy_until_dropped(f, uav)
    assert f.graph.spin_until(lambda: f.saw(uav, UavStatus.FAILED), 10), f.states[uav]
    failed = next(d for s, d in f.states[uav] if s == UavStatus.FAILED)
    assert failed == "MAV_CMD_DO_SET_MODE: MAV_RESULT_DENIED (hold after a stall: BRAKE)", failed
    f.fly()
    assert {d.sensor_id for d in f.data[uav] if d.ok} == read_before
    collected_once(f)
    no_sensor_lost(f.recorder.progress)


# -- a campaign: sortie after sortie, with a turnaround on the dock between them ----------------------
# uav_1 sits on a charging pad, uav_2's battery is swapped (its emulator stopped and a new one
# started: a new boot after a silent link); in the third sortie uav_2, neither charged nor swapped,
# is not ready in time and the sortie is re-planned without it.

CAMPAIGN_SCENARIO = str(Path(__file__).parent / "fixtures" / "mavlink_campaign_scenario.yaml")
READY_PCT = 90.0
CAMPAIGN = {"campaign": True, "campaign_horizon_s": 1e6, "recharge_s": 1.0}
TURNAROUND = {"turnaround_battery_pct": READY_PCT, "turnaround_timeout_s": 12.0}


def test_a_mavlink_campaign_charges_swaps_and_drops_a_vehicle_not_ready(fleet) -> None:
    f = fleet({"uav_1": dict(time_scale=10.0, charge_pct_s=1.0), "uav_2": dict(time_scale=10.0)},
              proxy_params=TURNAROUND, planner_params=CAMPAIGN, scenario_file=CAMPAIGN_SCENARIO)
    statuses: dict[str, list[UavStatus]] = {u: [] for u in f.uav_ids}
    for uav_id in f.uav_ids:
        f.recorder.create_subscription(UavStatus, itf.uav_topic(uav_id, "status"), statuses[uav_id].append,
                                       itf.STREAM)
    reports: list[CampaignStatus] = []
    f.recorder.create_subscription(CampaignStatus, itf.FLEET_CAMPAIGN, reports.append, itf.LATCHED)
    launches = lambda: [r for r in reports if r.flying]  # noqa: E731
    spin = f.graph.spin_until

    # sortie 0: both fly; uav_2 lands and its battery is swapped (the autopilot off, then a new boot)
    assert spin(lambda: launches() and statuses["uav_2"] and statuses["uav_2"][-1].state == UavStatus.LANDED
                and statuses["uav_2"][-1].plan_id == launches()[0].plan_id, 60), f.states
    old = f.emulators["uav_2"]
    old.stop()
    assert spin(lambda: "no HEARTBEAT" in statuses["uav_2"][-1].detail, 10), statuses["uav_2"][-1]
    # on the dock a silent link is no LOST (IDLE once the next sortie's route is in)
    assert statuses["uav_2"][-1].state in (UavStatus.LANDED, UavStatus.IDLE)
    f.emulators["uav_2"] = VehicleEmulator(dataclasses.replace(old.cfg)).start()

    # sortie 1: uav_1 takes off only once charged, uav_2 after its swap
    assert spin(lambda: len(launches()) >= 2, 60), reports
    sortie1 = launches()[1].plan_id
    assert spin(lambda: f.recorder.progress is not None and f.recorder.progress.finished
                and f.recorder.progress.plan_id >= sortie1, 90), f.states
    for uav_id in f.uav_ids:
        mine = [s for s in statuses[uav_id] if s.plan_id >= sortie1]
        waited = [s for s in mine if s.state == UavStatus.IDLE and s.detail.startswith("turnaround")]
        took_off = next(s for s in mine if s.state == UavStatus.TAKING_OFF)
        assert waited and sorted(mine[-1].sensors_collected), (uav_id, [(s.state, s.detail) for s in mine][:5])
        assert mine[-1].state == UavStatus.LANDED
        if uav_id == "uav_1":
            assert any("battery" in s.detail and "below" in s.detail for s in waited), waited[0].detail
            assert took_off.battery_pct >= READY_PCT - 1  # charged on the pad first (1 % for the climb)
    assert any("swapped" in s.detail for s in statuses["uav_2"] if s.plan_id >= sortie1)
    assert f.emulators["uav_2"].reached, "the new boot flew sortie 1"
    assert not f.recorder.progress.dropped_uavs

    # sortie 2: uav_2 landed at ~60 % with no charger and no swap: not ready in time -> FAILED, dropped
    assert spin(lambda: len(launches()) >= 3, 60), reports
    sortie2 = launches()[2].plan_id
    assert spin(lambda: f.recorder.progress.finished and f.recorder.progress.plan_id > sortie2, 90), f.states
    failed = [s for s in statuses["uav_2"] if s.state == UavStatus.FAILED]
    assert failed and failed[0].detail.startswith("not ready after turnaround: battery"), failed[:1]
    assert failed[0].plan_id == sortie2 and f.recorder.progress.dropped_uavs == ["uav_2"]
    replan = next(p for p in f.recorder.plans if p.plan_id > sortie2)
    assert not next(r for r in replan.routes if r.uav_id == "uav_2").waypoints
    # every sortie ended with each sensor collected once or abandoned with a reason
    for plan_id in (launches()[0].plan_id, sortie1, f.recorder.progress.plan_id):
        rows = (f.coordinator.store.get(f"sortie_ledger_{plan_id}") if plan_id != f.recorder.progress.plan_id
                else [[r.sensor_id, r.state, r.uav_id, r.reason] for r in f.recorder.progress.sensors])
        assert rows is not None and len(rows) == len(SCENARIO.sensors), plan_id
        assert all(state == SensorState.COLLECTED or reason for _, state, _, reason in rows), rows
    assert not f.emulators["uav_2"].armed  # it never flew sortie 2
