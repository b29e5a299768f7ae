"""The bridge against the real autopilot: ArduCopter 4.5.6 SITL (see conftest.py for the binary).

Planner, coordinator and one uav_proxy per vehicle (backend mavlink, TCP SERIAL0) on the ROS
graph; the test checks the vehicle itself through its own MAVLink link on SERIAL1: the mission
downloaded from the vehicle equals the plan's route, the vehicle is disarmed at the dock. Each
test prints its figures (time to arm, upload time, mission time at the speed-up used).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pymap3d
import pytest
import yaml
from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import SensorState, UavStatus
from uav_fleet_planner.backends.mavlink import COPTER_AUTO, COPTER_BRAKE, STALL_REASON
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.demo import MissionRecorder
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.link import MavLink
from uav_fleet_planner.mavlink.mission import build_mission, mission_differences
from uav_fleet_planner.mavlink.protocol import download_mission, set_message_interval, upload_mission
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

pytestmark = pytest.mark.sitl
mav = mavutil.mavlink
ROOT = Path(__file__).resolve().parents[2]
ONE = Path(__file__).parent / "fixtures" / "one_copter.yaml"
FLEET_SITL = ROOT / "config" / "fleet_sitl.yaml"


def node_params(doc: dict, section: str) -> list[Parameter]:
    """The parameters config/fleet_sitl.yaml gives node ``section`` (its own and ``/**``)."""
    values = {**doc.get("/**", {}).get("ros__parameters", {}), **doc.get(section, {}).get("ros__parameters", {})}
    if "scenario_file" in values and not Path(values["scenario_file"]).is_absolute():
        values["scenario_file"] = str(ROOT / values["scenario_file"])
    return [Parameter(k, value=v) for k, v in values.items()]


class SitlMission:
    """The graph of one test against SITL vehicles, with its state timeline."""

    def __init__(self, ros_graph, scenario_file: Path, proxy_params: dict[str, list[Parameter]],
                 planner_params: list[Parameter] = (), coordinator_params: list[Parameter] = ()):
        self.graph, ctx = ros_graph, ros_graph.context
        self.scenario = load_scenario(scenario_file)
        self.uav_ids = [u.id for u in self.scenario.uavs]
        common = [Parameter("scenario_file", value=str(scenario_file))]
        self.recorder = ros_graph.add(MissionRecorder(self.uav_ids, context=ctx))
        self.timeline: dict[str, list[tuple[float, int, int]]] = {u: [] for u in self.uav_ids}  # (wall, state, plan)
        for u in self.uav_ids:
            self.recorder.create_subscription(UavStatus, itf.uav_topic(u, "status"), self._on_status, itf.STREAM)
        self.t0 = time.monotonic()
        for u in self.uav_ids:
            ros_graph.add(UavProxyNode(context=ctx, namespace=u, parameter_overrides=[*common, *proxy_params[u]]))
        ros_graph.add(CoordinatorNode(context=ctx, parameter_overrides=[
            *common, Parameter("status_timeout_s", value=5.0), *coordinator_params]))
        ros_graph.add(PlannerNode(context=ctx, parameter_overrides=[
            *common, Parameter("time_limit_s", value=2.0), Parameter("replan_time_limit_s", value=0.5),
            Parameter("replan_margin_s", value=20.0), *planner_params]))

    def _on_status(self, msg: UavStatus) -> None:
        seen = self.timeline[msg.uav_id]
        if not seen or (seen[-1][1], seen[-1][2]) != (msg.state, msg.plan_id):
            seen.append((time.monotonic(), msg.state, msg.plan_id))

    def states(self, uav_id: str) -> list[int]:
        return [s for _, s, _ in self.timeline[uav_id]]

    def first(self, uav_id: str, state: int) -> float:
        return next(t for t, s, _ in self.timeline[uav_id] if s == state) - self.t0

    def route(self, plan_id: int, uav_id: str):
        plan = next(p for p in self.recorder.plans if p.plan_id == plan_id)
        return next(r for r in plan.routes if r.uav_id == uav_id)

    def check_states_follow_the_vehicle(self, uav_id: str) -> None:
        states = self.states(uav_id)
        assert states[states.index(UavStatus.TAKING_OFF) - 1] == UavStatus.IDLE, states
        assert UavStatus.TAKING_OFF not in states[states.index(UavStatus.EN_ROUTE):], states


def nothing_pending(progress) -> None:
    assert progress.finished and progress.pending == 0 and progress.assigned == 0, progress
    for row in progress.sensors:
        assert row.state in (SensorState.COLLECTED, SensorState.ABANDONED), row
        assert row.state == SensorState.COLLECTED or row.reason, row


def vehicle_link(sitl_vehicle) -> MavLink:
    """The test's own ground station on the vehicle's SERIAL1."""
    link = MavLink(f"tcp:127.0.0.1:{sitl_vehicle.gcs_port}", target_system=sitl_vehicle.sysid, source_system=250)
    assert link.wait_heartbeat(10.0), "no HEARTBEAT on SERIAL1"
    set_message_interval(link, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 4.0)
    return link


def check_on_the_vehicle(m: SitlMission, sitl_vehicle, uav_id: str, plan_id: int) -> float:
    """The vehicle's mission is plan ``plan_id``'s route; it is disarmed at the dock. Returns the
    time (s) one upload + download of that mission takes on this link."""
    uav = m.scenario.uav(uav_id)
    plan = build_mission(itf.flight_route(m.route(plan_id, uav_id), altitude_m=uav.altitude_m), "ardupilot")
    link = vehicle_link(sitl_vehicle)
    try:
        got = download_mission(link)
        assert mission_differences(plan, got) == [], got
        assert m.graph.spin_until(lambda: link.telemetry().position_valid, 5.0)
        tel = link.telemetry()
        dock_lat, dock_lon = m.scenario.to_geodetic(m.scenario.dock_x, m.scenario.dock_y)
        e, n, _ = pymap3d.geodetic2enu(tel.lat, tel.lon, 0.0, dock_lat, dock_lon, 0.0)
        assert not tel.armed and tel.rel_alt < 0.5 and math.hypot(e, n) < 3.0, (e, n, tel.rel_alt, tel.armed)
        t = time.monotonic()
        upload_mission(link, plan.items)
        upload_s = time.monotonic() - t
        assert mission_differences(plan, download_mission(link)) == []
        return upload_s
    finally:
        link.close()


def test_one_vehicle_uploads_arms_flies_hovers_and_lands_at_the_dock(ros_graph, sitl):
    """One SITL ArduCopter: the plan flies to the end with every sensor collected, the mission on
    the vehicle (downloaded) equals the plan, states follow the vehicle, it lands at the dock."""
    sc = load_scenario(ONE)
    u = sc.uavs[0]
    lat, lon = sc.to_geodetic(u.start_x, u.start_y)
    v = sitl(0, 1, (lat, lon, sc.origin_alt))
    speedup = v.speedup
    m = SitlMission(ros_graph, ONE, {"uav_1": [
        Parameter("uav_id", value="uav_1"), Parameter("backend", value="mavlink"),
        Parameter("connection", value=f"tcp:127.0.0.1:{v.port}"), Parameter("target_system", value=1),
        Parameter("battery_capacity_s", value=u.endurance_s)]})
    assert ros_graph.spin_until(lambda: m.recorder.finished, 300), m.timeline
    wall = time.monotonic() - m.t0
    nothing_pending(m.recorder.progress)
    assert m.recorder.progress.collected == len(sc.sensors) and [p.plan_id for p in m.recorder.plans] == [0]
    last = m.recorder.latest["uav_1"]
    assert last.state == UavStatus.LANDED and last.battery_s > u.reserve_s, (last.state, last.battery_s)
    m.check_states_follow_the_vehicle("uav_1")
    upload_s = check_on_the_vehicle(m, v, "uav_1", 0)
    arm = m.first("uav_1", UavStatus.TAKING_OFF)
    flight = m.first("uav_1", UavStatus.LANDED) - arm
    print(f"\nSITL x{speedup:g}, 1 vehicle, {len(sc.sensors)} sensors: armed {arm:.1f} s wall after start-up "
          f"(~{arm * speedup:.0f} vehicle s), upload of {len(build_mission(itf.flight_route(m.route(0, 'uav_1'))).items)}"
          f" items {upload_s:.2f} s, take-off to landed {flight:.1f} s wall (~{flight * speedup:.0f} vehicle s; "
          f"planned {m.route(0, 'uav_1').planned_duration_s:.0f} s), mission {wall:.1f} s wall in all; "
          f"battery at landing {last.battery_pct:.0f} % = {last.battery_s:.0f} s")


def test_two_vehicles_one_killed_mid_flight_is_replanned(ros_graph, sitl):
    """config/fleet_sitl.yaml as given: uav_2's SITL is killed mid-flight -> LOST, re-plan; the
    survivor's mission on the vehicle equals the new plan; nothing pending at the end."""
    doc = yaml.safe_load(FLEET_SITL.read_text())
    scenario_file = ROOT / doc["/**"]["ros__parameters"]["scenario_file"]
    sc = load_scenario(scenario_file)
    vehicles = {}
    for i, u in enumerate(sc.uavs):
        lat, lon = sc.to_geodetic(u.start_x, u.start_y)
        vehicles[u.id] = sitl(i, i + 1, (lat, lon, sc.origin_alt))
    m = SitlMission(ros_graph, scenario_file, {u.id: node_params(doc, f"/{u.id}/uav_proxy") for u in sc.uavs},
                    planner_params=node_params(doc, "/planner"), coordinator_params=node_params(doc, "/coordinator"))
    first_wp = lambda: any(s == UavStatus.COLLECTING for _, s, _ in m.timeline["uav_2"])  # noqa: E731
    assert ros_graph.spin_until(first_wp, 180), m.timeline
    vehicles["uav_2"].kill()
    killed = time.monotonic()
    assert ros_graph.spin_until(lambda: m.recorder.latest["uav_2"].state == UavStatus.LOST, 10), m.timeline
    lost_after = time.monotonic() - killed
    assert ros_graph.spin_until(lambda: len(m.recorder.plans) >= 2, 15), "no re-plan"
    new_plan = m.recorder.plans[-1].plan_id
    assert ros_graph.spin_until(lambda: m.recorder.finished, 300), m.timeline
    nothing_pending(m.recorder.progress)
    assert "uav_2" in m.recorder.progress.dropped_uavs
    assert m.recorder.latest["uav_1"].state == UavStatus.LANDED and m.recorder.latest["uav_1"].plan_id == new_plan
    m.check_states_follow_the_vehicle("uav_1")
    check_on_the_vehicle(m, vehicles["uav_1"], "uav_1", new_plan)
    orphans = {s for w in m.route(0, "uav_2").waypoints for s in w.sensor_ids} - set(
        m.recorder.latest["uav_2"].sensors_collected)
    taken = orphans & {s for w in m.route(new_plan, "uav_1").waypoints for s in w.sensor_ids}
    p = m.recorder.progress
    print(f"\nSITL x{vehicles['uav_1'].speedup:g}, 2 vehicles: uav_2 LOST {lost_after:.1f} s after its SITL was killed, plan "
          f"{new_plan} gave uav_1 {len(taken)}/{len(orphans)} of its orphans; {p.collected} collected, "
          f"{p.abandoned} abandoned of {p.total}; mission {time.monotonic() - m.t0:.1f} s wall")


def test_a_frozen_proxy_holds_its_vehicle_on_resume_and_reports_nothing_it_did_not_read(ros_graph, sitl):
    """Issue 8 on the real autopilot: uav_1's proxy stops running (its companion computer frozen)
    once it has read a sensor; ArduCopter flies AUTO on past a waypoint, the coordinator drops
    uav_1 and re-plans (nobody left: an empty route). On resume the proxy reports the waypoints
    passed meanwhile as not read, puts the vehicle in BRAKE (seen in its HEARTBEATs on SERIAL1),
    then flies the empty route: it lands at the dock with the plan-1 mission on board."""
    sc = load_scenario(ONE)
    u = sc.uavs[0]
    lat, lon = sc.to_geodetic(u.start_x, u.start_y)
    v = sitl(0, 1, (lat, lon, sc.origin_alt))
    m = SitlMission(ros_graph, ONE, {"uav_1": [
        Parameter("uav_id", value="uav_1"), Parameter("backend", value="mavlink"),
        Parameter("connection", value=f"tcp:127.0.0.1:{v.port}"), Parameter("target_system", value=1),
        Parameter("battery_capacity_s", value=u.endurance_s)]})
    proxy = next(n for n in ros_graph.nodes if isinstance(n, UavProxyNode))
    assert ros_graph.spin_until(lambda: "uav_1" in m.recorder.latest and m.recorder.latest["uav_1"].sensors_collected,
                                300), m.timeline
    link = vehicle_link(v)
    try:
        set_message_interval(link, mav.MAVLINK_MSG_ID_MISSION_CURRENT, 4.0)
        assert ros_graph.spin_until(lambda: link.telemetry().mission_current > 0, 10)
        ros_graph.executor.remove_node(proxy)
        frozen = time.monotonic()
        read_before = set(m.recorder.latest["uav_1"].sensors_collected)
        current = link.telemetry().mission_current
        assert ros_graph.spin_until(lambda: "uav_1" in (m.recorder.progress.dropped_uavs if m.recorder.progress else [])
                                    and len(m.recorder.plans) >= 2 and link.telemetry().mission_current > current,
                                    60), (link.telemetry().mission_current, current)
        assert link.telemetry().custom_mode == COPTER_AUTO, "the vehicle must fly AUTO on while its proxy is frozen"
        with link.subscribe(["HEARTBEAT"]) as beats:
            ros_graph.executor.add_node(proxy)
            resumed = time.monotonic()
            # the coordinator may finish while uav_1 is frozen (its only UAV dropped): wait for the vehicle too
            assert ros_graph.spin_until(lambda: m.recorder.latest["uav_1"].state == UavStatus.LANDED
                                        and m.recorder.finished, 300), m.timeline
            modes = []
            while (hb := beats.get(0.0)) is not None:
                if hb.get_srcSystem() == 1 and (not modes or modes[-1] != hb.custom_mode):
                    modes.append(hb.custom_mode)
    finally:
        link.close()
    last = m.recorder.latest["uav_1"]
    assert set(last.sensors_collected) == read_before, "reads reported that the frozen proxy could not make"
    stalled = {sid for sid, why in zip(last.sensors_missed, last.missed_reasons) if why == STALL_REASON}
    assert stalled, list(zip(last.sensors_missed, last.missed_reasons))
    assert COPTER_BRAKE in modes and COPTER_AUTO in modes[modes.index(COPTER_BRAKE):], modes
    assert last.state == UavStatus.LANDED and last.plan_id >= 1 and not m.route(last.plan_id, "uav_1").waypoints
    nothing_pending(m.recorder.progress)
    check_on_the_vehicle(m, v, "uav_1", last.plan_id)  # the empty route's mission, disarmed at the dock
    print(f"\nSITL x{v.speedup:g}, frozen proxy: frozen {resumed - frozen:.1f} s wall, {len(stalled)} sensors passed "
          f"and reported not read, modes after resume {modes}; landed at the dock on plan {last.plan_id}")


SHORT = Path(__file__).parent / "fixtures" / "short_endurance.yaml"


def test_a_pack_bigger_than_the_stated_endurance_flies_the_mission_to_the_end(ros_graph, sitl):
    """The scenario states endurance_s 200, the SITL pack lasts ~360 s: the proxies report the
    vehicle's battery (above 200 s), both vehicles fly the whole mission, nobody is dropped,
    nothing is abandoned, and the planning used at most the endurance."""
    sc = load_scenario(SHORT)
    vehicles = {}
    for i, u in enumerate(sc.uavs):
        lat, lon = sc.to_geodetic(u.start_x, u.start_y)
        vehicles[u.id] = sitl(i, i + 1, (lat, lon, sc.origin_alt))
    pack_s = 360.0
    m = SitlMission(ros_graph, SHORT, {u.id: [
        Parameter("uav_id", value=u.id), Parameter("backend", value="mavlink"),
        Parameter("connection", value=f"tcp:127.0.0.1:{vehicles[u.id].port}"), Parameter("target_system", value=i + 1),
        Parameter("battery_capacity_s", value=pack_s)] for i, u in enumerate(sc.uavs)},
        planner_params=[Parameter("mode", value="non_collaborative")])
    batteries: dict[str, float] = {}
    for u in m.uav_ids:
        m.recorder.create_subscription(UavStatus, itf.uav_topic(u, "status"), lambda s: batteries.__setitem__(
            s.uav_id, max(batteries.get(s.uav_id, 0.0), s.battery_s)), itf.STREAM)
    coordinator = next(n for n in ros_graph.nodes if isinstance(n, CoordinatorNode))
    assert ros_graph.spin_until(lambda: m.recorder.finished, 400), m.timeline
    p = m.recorder.progress
    nothing_pending(p)
    assert not p.dropped_uavs and p.abandoned == 0 and p.collected == len(sc.sensors), p
    assert all(batteries[u] > 200.0 for u in m.uav_ids), batteries  # the vehicles' own figure
    assert all(coordinator.latest[u].battery_s <= 200.0 for u in m.uav_ids)
    for u in m.uav_ids:
        assert m.recorder.latest[u].state == UavStatus.LANDED, m.timeline
        m.check_states_follow_the_vehicle(u)
    print(f"\nSITL x{vehicles['uav_1'].speedup:g}, 2 vehicles, endurance_s 200 against a ~{pack_s:.0f} s pack: "
          f"highest battery reported {max(batteries.values()):.0f} s; {p.collected}/{p.total} collected, plans "
          f"{[q.plan_id for q in m.recorder.plans]}; mission {time.monotonic() - m.t0:.1f} s wall")
