"""uav_proxy on real DDS in one process: a test-published /clock, routes in, status/uploads out."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import BatteryState
from uav_fleet_msgs.msg import Route, RouteWaypoint, SensorData, SensorHello, UavStatus

from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.nodes.interfaces import LATCHED, STREAM, point, uav_topic
from uav_fleet_planner.nodes.uav_proxy import ProxyConfigError, UavProxyNode

FIXTURE = Path(__file__).parent / "fixtures" / "proxy_scenario.yaml"
SCENARIO = load_scenario(FIXTURE)
T_START = 1000.0  # sim time of the first /clock
SIM_STEP = 0.25  # sim seconds per 10 ms of wall time: 25x
RATE_HZ = 20.0
# (cp id, x, y, sensors) of the test route.
CP1 = (1, 105.0, 5.0, (1, 2))
CP2 = (2, 100.0, 100.0, (3,))
ROSOUT_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def route_msg(plan_id: int, cps=(CP1, CP2), uav_id: str = "uav_1") -> Route:
    lat, lon = SCENARIO.to_geodetic(0.0, 0.0)
    waypoints = []
    for cp_id, x, y, sensors in cps:
        wlat, wlon = SCENARIO.to_geodetic(x, y) if math.isfinite(x) else (math.nan, math.nan)
        waypoints.append(RouteWaypoint(cp_id=cp_id, position=point(x, y, 20.0), latitude=wlat, longitude=wlon,
                                       altitude=20.0, sensor_ids=list(sensors), arrival_s=0.0, departure_s=2.0))
    return Route(uav_id=uav_id, plan_id=plan_id, start=point(0, 0), dock=point(0, 0), dock_latitude=lat,
                 dock_longitude=lon, waypoints=waypoints)


class Harness(Node):
    """Publishes /clock and routes, records everything the proxy says."""

    def __init__(self, context, uav_id: str = "uav_1") -> None:
        super().__init__("proxy_test_harness", context=context)
        self.sim_t = T_START
        self.clock_running = True  # False: /clock stands still
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.route_pub = self.create_publisher(Route, uav_topic(uav_id, "route"), LATCHED)
        self.create_timer(0.01, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.status: list[UavStatus] = []
        self.pose: list[PoseStamped] = []
        self.battery: list[BatteryState] = []
        self.hello: list[SensorHello] = []
        self.data: list[SensorData] = []
        self.logs: list[Log] = []
        self.create_subscription(UavStatus, uav_topic(uav_id, "status"), self._on_status, STREAM)
        self.create_subscription(PoseStamped, uav_topic(uav_id, "pose"), self.pose.append, STREAM)
        self.create_subscription(BatteryState, uav_topic(uav_id, "battery"), self.battery.append, STREAM)
        self.create_subscription(SensorHello, uav_topic(uav_id, "sensor_hello"), self.hello.append, STREAM)
        self.create_subscription(SensorData, uav_topic(uav_id, "sensor_data"), self.data.append, STREAM)
        self.create_subscription(Log, "/rosout", self._on_log, ROSOUT_QOS)

    def _tick(self) -> None:
        if not self.clock_running:
            return
        self.sim_t += SIM_STEP
        ns = int(self.sim_t * 1e9)
        self.clock_pub.publish(ClockMsg(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))

    def _on_status(self, msg: UavStatus) -> None:
        self.status.append(msg)

    def _on_log(self, msg: Log) -> None:
        if msg.name.endswith("uav_proxy"):
            self.logs.append(msg)

    def logged(self, text: str, level: int | None = None) -> bool:
        return any(text in m.msg and (level is None or m.level == level) for m in self.logs)

    @property
    def state(self) -> int | None:
        return self.status[-1].state if self.status else None


def proxy(ros_graph, uav_id: str = "uav_1", **params) -> UavProxyNode:
    overrides = [Parameter("uav_id", value=uav_id), Parameter("scenario_file", value=str(FIXTURE)),
                 Parameter("use_sim_time", value=True), Parameter("status_rate_hz", value=RATE_HZ)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return UavProxyNode(context=ros_graph.context, namespace=f"/{uav_id}", parameter_overrides=overrides)


@pytest.fixture
def world(ros_graph):
    """(harness, add_proxy): the harness spinning, a factory adding a proxy to the graph."""
    harness = ros_graph.add(Harness(ros_graph.context))
    return harness, lambda **kw: ros_graph.add(proxy(ros_graph, **kw))


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_flies_route_and_lands_at_dock(ros_graph, world):
    h, add = world
    add()
    assert ros_graph.spin_until(lambda: h.status, 10.0), "no status from the proxy"
    assert h.state == UavStatus.IDLE and h.status[-1].plan_id == 0
    h.route_pub.publish(route_msg(1))
    assert ros_graph.spin_until(lambda: h.state == UavStatus.LANDED, 20.0), f"state {h.state}"
    last = h.status[-1]
    assert last.plan_id == 1 and last.uav_id == "uav_1"
    assert sorted(last.sensors_collected) == [1, 2, 3] and not last.sensors_missed
    p = last.pose.position
    assert (p.x, p.y, p.z) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)  # at the dock
    # climb 5 + 105.12 m + 2 x 2 s + 95.13 m + 2 s + 141.42 m at 10 m/s + descend 5 = 50.167 s
    flight = 5 + math.hypot(105, 5) / 10 + 4 + math.hypot(5, 95) / 10 + 2 + math.hypot(100, 100) / 10 + 5
    assert last.battery_s == pytest.approx(300.0 - flight, abs=1e-6)
    assert SCENARIO.uav("uav_1").reserve_s < last.battery_s < 300.0
    assert last.battery_pct == pytest.approx(100 * (300.0 - flight) / 300.0, rel=1e-5)
    states = [s.state for s in h.status]
    for s in (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE, UavStatus.COLLECTING, UavStatus.RETURNING):
        assert s in states
    # uploads: each once, hello before data, cp ids from the route
    assert ros_graph.spin_until(lambda: len(h.data) >= 3 and len(h.hello) >= 3, 2.0)
    assert [(d.sensor_id, d.ok, d.data_bytes) for d in h.data] == [(1, True, 1000), (2, True, 1000),
                                                                   (3, True, 1000)]
    assert all(d.upload_s == pytest.approx(2.0) and d.uav_id == "uav_1" for d in h.data)
    assert [(m.sensor_id, m.cp_id) for m in h.hello] == [(1, 1), (2, 1), (3, 2)]
    assert all(stamp_s(m) < stamp_s(d) for m, d in zip(h.hello, h.data))
    # pose and battery streams
    assert h.pose and all(m.header.frame_id == "map" for m in h.pose)
    assert all(0.0 <= b.percentage <= 1.0 and b.present for b in h.battery)
    statuses = {b.power_supply_status for b in h.battery}
    assert BatteryState.POWER_SUPPLY_STATUS_DISCHARGING in statuses
    # keeps publishing the final status after landing, on a wall-clock timer: also while the
    # simulated clock stands still (a timer on the 25x clock would stop)
    h.clock_running = False
    n = len(h.status)
    assert ros_graph.spin_until(lambda: len(h.status) >= n + 5, 10.0), len(h.status) - n
    assert all(s.state == UavStatus.LANDED for s in h.status[n:])
    assert len(h.data) == 3  # no upload published twice
    assert h.battery[-1].power_supply_status == BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING
    assert h.logged("taking off: plan 1")


def test_fail_at_s_reports_failed(ros_graph, world):
    h, add = world
    add(fail_at_s=8.0)
    h.route_pub.publish(route_msg(1))
    assert ros_graph.spin_until(lambda: h.state == UavStatus.FAILED, 20.0), f"state {h.state}"
    last = h.status[-1]
    assert "failure injected" in last.detail
    assert sorted(last.sensors_missed) == [1, 2, 3] and len(last.missed_reasons) == 3
    take_off = min(stamp_s(s) for s in h.status if s.state != UavStatus.IDLE)
    assert stamp_s(last) >= take_off + 8.0


def test_link_lost_silences_the_proxy(ros_graph, world):
    h, add = world
    add(link_lost_at_s=8.0)
    h.route_pub.publish(route_msg(1))
    assert ros_graph.spin_until(lambda: any(s.state != UavStatus.IDLE for s in h.status), 10.0)
    take_off = min(stamp_s(s) for s in h.status if s.state != UavStatus.IDLE)
    assert ros_graph.spin_until(lambda: h.sim_t > take_off + 20.0, 10.0)
    ros_graph.spin_for(0.3)  # let in-flight messages land
    n = len(h.status)
    ros_graph.spin_for(1.0)
    assert len(h.status) == n, "status kept arriving after the link loss"
    assert max(stamp_s(s) for s in h.status) <= take_off + 8.0 + 1.0
    assert h.status[-1].state in (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE)
    assert ros_graph.spin_until(lambda: h.logged("link lost"), 2.0)


def test_rejects_malformed_and_foreign_routes(ros_graph, world):
    h, add = world
    add()
    assert ros_graph.spin_until(lambda: h.status, 10.0)
    h.route_pub.publish(route_msg(5, cps=((1, math.nan, 5.0, (1,)),)))
    assert ros_graph.spin_until(lambda: h.logged("non-finite", Log.ERROR), 5.0), [m.msg for m in h.logs]
    h.route_pub.publish(route_msg(6, uav_id="uav_2"))
    assert ros_graph.spin_until(lambda: h.logged("'uav_2'", Log.WARN), 5.0), [m.msg for m in h.logs]
    n = len(h.status)
    ros_graph.spin_for(0.5)
    assert len(h.status) > n, "the proxy stopped publishing"
    assert all(s.state == UavStatus.IDLE and s.plan_id == 0 for s in h.status)
    # a good route afterwards is flown (rejected plan ids do not count)
    h.route_pub.publish(route_msg(1))
    assert ros_graph.spin_until(lambda: h.state == UavStatus.LANDED, 20.0)
    assert sorted(h.status[-1].sensors_collected) == [1, 2, 3]


def test_replan_in_flight_and_stale_route(ros_graph, world):
    h, add = world
    add()
    h.route_pub.publish(route_msg(2, cps=(CP1,)))
    assert ros_graph.spin_until(lambda: h.state in (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE), 10.0)
    h.route_pub.publish(route_msg(3, cps=(CP1, CP2)))
    assert ros_graph.spin_until(lambda: h.logged("re-planned: plan 3"), 5.0)
    h.route_pub.publish(route_msg(1))
    assert ros_graph.spin_until(lambda: h.logged("ignored route of plan 1"), 5.0)
    assert ros_graph.spin_until(lambda: h.state == UavStatus.LANDED, 20.0)
    last = h.status[-1]
    assert last.plan_id == 3 and sorted(last.sensors_collected) == [1, 2, 3]


def test_battery_fault_returns_early(ros_graph, world):
    h, add = world
    # 300 - 8 - 240 = 52 s left at 8 s: 14 s beyond home + landing + reserve; it flies on ~7 s, turns back
    add(battery_fault_at_s=8.0, battery_fault_drop_pct=80.0)
    h.route_pub.publish(route_msg(1))
    assert ros_graph.spin_until(lambda: h.state in (UavStatus.LANDED, UavStatus.FAILED), 20.0)
    last = h.status[-1]
    assert last.state == UavStatus.LANDED
    assert last.battery_s == pytest.approx(SCENARIO.uav("uav_1").reserve_s, abs=1e-6)  # lands on the reserve
    assert last.sensors_missed and all("reserve" in r for r in last.missed_reasons)
    assert min(b.percentage for b in h.battery) < 0.15


def test_configuration_errors(ros_context):
    def make(**params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        return UavProxyNode(context=ros_context, parameter_overrides=overrides)

    with pytest.raises(ProxyConfigError, match=r"'uav_9'.*known: uav_1, uav_2"):
        make(uav_id="uav_9", scenario_file=str(FIXTURE))
    with pytest.raises(ProxyConfigError, match="uav_id is required"):
        make(scenario_file=str(FIXTURE))
    with pytest.raises(ProxyConfigError, match="backend: 'gazebo' is not one of sim, mavlink"):
        make(uav_id="uav_1", scenario_file=str(FIXTURE), backend="gazebo")
    with pytest.raises(ProxyConfigError, match="needs the parameter connection"):
        make(uav_id="uav_1", scenario_file=str(FIXTURE), backend="mavlink")
    with pytest.raises(ProxyConfigError, match="autopilot") as err:
        make(uav_id="uav_1", scenario_file=str(FIXTURE), backend="mavlink", connection="udpin:127.0.0.1:9",
             autopilot="inav", signing_key="s3cret")
    assert "s3cret" not in str(err.value)
    with pytest.raises(ProxyConfigError, match="battery_fault_drop_pct out of range"):
        make(uav_id="uav_1", scenario_file=str(FIXTURE), battery_fault_drop_pct=150.0)
    with pytest.raises(ProxyConfigError, match="nope.yaml"):
        make(uav_id="uav_1", scenario_file="/nope.yaml")
    node = make(uav_id="uav_4")  # the built-in default scenario has uav_1..uav_4
    assert node.scenario.name == "mount_dandenong_128"
    node.destroy_node()


def test_main_exits_non_zero_on_unknown_uav():
    proc = subprocess.run(
        [sys.executable, "-m", "uav_fleet_planner.nodes.uav_proxy", "--ros-args", "-p", "uav_id:=uav_9",
         "-p", f"scenario_file:={FIXTURE}"],
        capture_output=True, text=True, timeout=60, env=os.environ.copy())
    assert proc.returncode == 2, proc.stderr
    assert "uav_9" in proc.stderr and "uav_1, uav_2" in proc.stderr


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def mavlink_proxy(ros_graph, port: int, **params) -> UavProxyNode:
    """uav_1's proxy on the MAVLink backend, listening on loopback UDP ``port``, on the graph."""
    return ros_graph.add(UavProxyNode(context=ros_graph.context, namespace="/uav_1", parameter_overrides=[
        Parameter("uav_id", value="uav_1"), Parameter("scenario_file", value=str(FIXTURE)),
        Parameter("backend", value="mavlink"), Parameter("connection", value=f"udpin:127.0.0.1:{port}"),
        Parameter("heartbeat_timeout_s", value=2.5), Parameter("status_rate_hz", value=RATE_HZ),
        *(Parameter(k, value=v) for k, v in params.items())]))


def emulated_vehicle(port: int):
    """The emulated autopilot sending to loopback UDP ``port``, at the fixture's home, 10x time."""
    from uav_fleet_planner.testing.emulator import EmulatorConfig, VehicleEmulator

    return VehicleEmulator(EmulatorConfig(
        f"udpout:127.0.0.1:{port}", home_lat=SCENARIO.origin_lat, home_lon=SCENARIO.origin_lon,
        home_alt=SCENARIO.origin_alt, time_scale=10.0, speed_mps=10.0, climb_mps=5.0, descent_mps=5.0,
        battery_drain_pct_s=0.2)).start()


def test_mavlink_backend_against_the_emulator(ros_graph):
    """The same route on the MAVLink backend, flown by the emulated autopilot (wall clock)."""
    port = free_udp_port()
    h = ros_graph.add(Harness(ros_graph.context))
    mavlink_proxy(ros_graph, port)
    emu = emulated_vehicle(port)
    try:
        h.route_pub.publish(route_msg(1))
        done = (UavStatus.LANDED, UavStatus.FAILED, UavStatus.LOST)
        assert ros_graph.spin_until(lambda: h.state in done, 40.0), f"state {h.state}"
        last = h.status[-1]
        assert last.state == UavStatus.LANDED, last.detail
        assert sorted(last.sensors_collected) == [1, 2, 3]
        assert ros_graph.spin_until(lambda: len(h.data) >= 3, 2.0)
        assert sorted((d.sensor_id, d.ok, d.data_bytes) for d in h.data) == [(1, True, 1000), (2, True, 1000),
                                                                            (3, True, 1000)]
        assert sorted((m.sensor_id, m.cp_id) for m in h.hello) == [(1, 1), (2, 1), (3, 2)]
    finally:
        emu.stop()


def test_mavlink_backend_gives_the_vehicle_the_scenarios_fence(ros_graph, tmp_path):
    """A scenario with a geofence and a no-fly zone: the emulated vehicle holds them as its fence
    (the scenario's lat/lon) and has it enabled once the proxy has loaded the route."""
    import socket

    import yaml

    from uav_fleet_planner.core.scenario import load_scenario
    from uav_fleet_planner.testing.emulator import EmulatorConfig, VehicleEmulator
    from uav_fleet_planner.mavlink.fence import build_fence

    doc = yaml.safe_load(FIXTURE.read_text())
    doc["geofence"] = {"polygon": [[-20, -20], [300, -20], [300, 300], [-20, 300]]}
    doc["no_fly"] = [{"circle": {"x": 250, "y": 250, "radius_m": 20}}]
    fenced = tmp_path / "fenced.yaml"
    fenced.write_text(yaml.safe_dump(doc))
    sc = load_scenario(fenced)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    h = ros_graph.add(Harness(ros_graph.context))
    ros_graph.add(UavProxyNode(context=ros_graph.context, namespace="/uav_1", parameter_overrides=[
        Parameter("uav_id", value="uav_1"), Parameter("scenario_file", value=str(fenced)),
        Parameter("backend", value="mavlink"), Parameter("connection", value=f"udpin:127.0.0.1:{port}"),
        Parameter("heartbeat_timeout_s", value=2.5), Parameter("status_rate_hz", value=RATE_HZ)]))
    emu = VehicleEmulator(EmulatorConfig(
        f"udpout:127.0.0.1:{port}", home_lat=sc.origin_lat, home_lon=sc.origin_lon, home_alt=sc.origin_alt)).start()
    try:
        h.route_pub.publish(route_msg(1))
        # the fence goes up before the route, and a status names plan 1 only once the route is
        # verified on board: wait for the vehicle to take off on it
        assert ros_graph.spin_until(lambda: h.state in (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE, UavStatus.FAILED,
                                                        UavStatus.LOST), 30.0), f"state {h.state}"
        assert h.state in (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE) and h.status[-1].plan_id == 1, \
            h.status[-1].detail
        named = [m.plan_id for m in h.status]  # none (0) until the upload is verified, then plan 1 for good
        assert set(named) <= {0, 1} and named == sorted(named), named
        want = build_fence(sc.airspace, (sc.origin_lat, sc.origin_lon, sc.origin_alt))
        assert [(m.command, m.x, m.y) for m in emu.fence] == [
            (w.command, int(round(w.lat * 1e7)), int(round(w.lon * 1e7))) for w in want]
        assert len(emu.fence) == 5 and emu.params["FENCE_ENABLE"] == 1.0
    finally:
        emu.stop()


def test_mavlink_next_sortie_after_the_operator_confirms_the_swap(ros_graph):
    """After a sortie the MAVLink proxy holds the vehicle on the dock (its battery never back at
    turnaround_battery_pct 100) until ~/confirm_swap; then it flies the next sortie's route and
    reports each sensor read again."""
    from std_srvs.srv import Trigger

    port = free_udp_port()
    h = ros_graph.add(Harness(ros_graph.context))
    mavlink_proxy(ros_graph, port, turnaround_battery_pct=100.0)
    client = h.create_client(Trigger, "/uav_1/uav_proxy/confirm_swap")

    def confirm() -> Trigger.Response:
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        assert ros_graph.spin_until(future.done, 10.0)
        return future.result()

    emu = emulated_vehicle(port)
    done = (UavStatus.LANDED, UavStatus.FAILED, UavStatus.LOST)
    try:
        refused = confirm()
        assert not refused.success and refused.message == "uav_1 is not on the dock after a sortie: no swap to confirm"
        h.route_pub.publish(route_msg(1))
        assert ros_graph.spin_until(lambda: h.state in done, 40.0), f"state {h.state}"
        assert h.status[-1].state == UavStatus.LANDED, h.status[-1].detail
        h.route_pub.publish(route_msg(2))
        assert ros_graph.spin_until(lambda: h.status[-1].plan_id == 2, 5.0)
        waiting = h.status[-1]
        assert waiting.state == UavStatus.IDLE and waiting.detail.startswith("turnaround: battery"), waiting.detail
        assert not waiting.sensors_collected and not emu.armed
        confirmed = confirm()
        assert confirmed.success and confirmed.message == "uav_1: battery swap confirmed"
        assert ros_graph.spin_until(lambda: h.state == UavStatus.TAKING_OFF, 20.0), h.status[-1].detail
        assert ros_graph.spin_until(lambda: h.state in done, 40.0), f"state {h.state}"
        assert h.status[-1].state == UavStatus.LANDED and sorted(h.status[-1].sensors_collected) == [1, 2, 3]
        assert ros_graph.spin_until(lambda: len(h.data) >= 6, 2.0)
        assert sorted(d.sensor_id for d in h.data if d.ok) == [1, 1, 2, 2, 3, 3]  # once per sortie
        assert h.logged("uav_1: battery swap confirmed")
    finally:
        emu.stop()
