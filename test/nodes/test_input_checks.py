"""Input from the graph is checked where it enters the planner and the coordinator.

Each test shows one defect at the smallest size: a status sent on another UAV's topic, a
plausible battery above the endurance (used, capped, reported once), a field that cannot be
true (left out, the rest used), a UAV whose every status is refused (dropped, saying why), a
NaN sensor, a burst of sensor updates, a re-plan giving work to a dropped UAV, a re-plan
request with unknown ids or nothing new, a flood of bad statuses.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from uav_fleet_msgs.msg import SensorNetworkUpdate, SensorNode, SensorState, UavStatus
from uav_fleet_msgs.srv import Replan
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.diagnostics import DIAGNOSTICS
from uav_fleet_planner.nodes.planner import PlannerNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


@pytest.fixture
def planner(ros_graph) -> PlannerNode:
    return ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5),
        Parameter("replan_time_limit_s", value=0.3)]))


@pytest.fixture
def probe(ros_graph) -> Node:
    return ros_graph.add(Node("input_probe", context=ros_graph.context))


def _added(sensor_id: int, x: float, y: float) -> SensorNetworkUpdate:
    sensor = SensorNode(id=sensor_id, priority=60.0, buffer_fill=0.5, residual_energy=1.0, alive=True)
    sensor.position.x, sensor.position.y = x, y
    return SensorNetworkUpdate(event=SensorNetworkUpdate.ADDED, sensor=sensor)


def _call(ros_graph, probe: Node, request: Replan.Request) -> Replan.Response:
    client = probe.create_client(Replan, itf.REPLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=5)
    future = client.call_async(request)
    assert ros_graph.spin_until(future.done, timeout=15)
    return future.result()


def _coordinator_and_uav_1_status(ros_graph, probe: Node):
    """A coordinator with plan 0 applied, and a publisher on /uav_1/status that it and the planner hear."""
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO)]))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=10)
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=20)
    return coordinator, pub


def test_a_status_on_another_uavs_topic_grounds_nobody(ros_graph, planner, probe) -> None:
    """/uav_1/status saying uav_2 FAILED is refused by both nodes; an unknown state too."""
    coordinator, pub = _coordinator_and_uav_1_status(ros_graph, probe)
    refused = planner._refused
    pub.publish(UavStatus(uav_id="uav_2", state=UavStatus.FAILED, battery_s=500.0))
    pub.publish(UavStatus(uav_id="uav_1", state=200, battery_s=500.0))
    assert ros_graph.spin_until(lambda: planner._refused >= refused + 2)
    assert "uav_2" not in planner.latest_status and "uav_1" not in planner.latest_status
    assert "uav_2" not in coordinator.latest and "uav_2" not in coordinator.dropped
    assert "uav_1" not in coordinator.latest
    good = UavStatus(uav_id="uav_1", state=UavStatus.EN_ROUTE, battery_s=1000.0)
    pub.publish(good)
    assert ros_graph.spin_until(lambda: "uav_1" in planner.latest_status and "uav_1" in coordinator.latest)


def _diagnostics(probe: Node, seen: list[DiagnosticStatus]) -> None:
    probe.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: seen.extend(m.status), 10)


def test_a_battery_above_the_endurance_is_planned_as_the_endurance_and_reported_once(
        ros_graph, planner, probe, capfd) -> None:
    """A bigger pack than the scenario states: the status is used (position, state, collected),
    the battery planned as 1200 s, one WARN line per node and the note on /diagnostics."""
    coordinator, pub = _coordinator_and_uav_1_status(ros_graph, probe)
    seen: list[DiagnosticStatus] = []
    _diagnostics(probe, seen)
    capfd.readouterr()
    coordinator.set_parameters([Parameter("status_timeout_s", value=60.0)])  # no drop while the test looks
    sensor = planner.plans[0].uav("uav_1").sensor_ids[0]
    for n in range(3):
        status = UavStatus(uav_id="uav_1", state=UavStatus.EN_ROUTE, battery_s=1500.0 - n, current_waypoint=0,
                           sensors_collected=[sensor], plan_id=0)
        status.pose.position.x = 123.0
        pub.publish(status)
    assert ros_graph.spin_until(lambda: coordinator.latest.get("uav_1") is not None
                                and coordinator.latest["uav_1"].battery_s == 1200.0
                                and planner.latest_status.get("uav_1") is not None
                                and planner.latest_status["uav_1"].battery_s == 1200.0)
    note = "s of battery, more than its endurance 1200 s: planning with 1200 s"
    noted = lambda node: any(note in s.message and s.level == DiagnosticStatus.WARN  # noqa: E731
                             and s.name == f"/{node}: uav_1 link" for s in seen)
    assert ros_graph.spin_until(lambda: noted("planner") and noted("coordinator"), timeout=10), \
        {(s.name, s.level, s.message) for s in seen}
    assert planner.latest_status["uav_1"].pose.position.x == 123.0
    assert coordinator.ledger.get(sensor).state == SensorState.COLLECTED and "uav_1" not in coordinator.dropped
    lines = [line for line in capfd.readouterr().err.splitlines() if "more than its endurance" in line]
    assert len(lines) == 2, lines  # once by the planner, once by the coordinator
    assert all(line.endswith("uav_1 reports 1500 s of battery, more than its endurance 1200 s: planning with 1200 s")
               for line in lines)


def test_a_bad_field_leaves_the_rest_of_a_status_in_use(ros_graph, planner, probe) -> None:
    """A NaN battery or position: the previous battery, position kept; state and reads used."""
    coordinator, pub = _coordinator_and_uav_1_status(ros_graph, probe)
    first = UavStatus(uav_id="uav_1", state=UavStatus.TAKING_OFF, battery_s=900.0)
    first.pose.position.x = 150.0
    pub.publish(first)
    assert ros_graph.spin_until(lambda: "uav_1" in coordinator.latest and "uav_1" in planner.latest_status)
    sensor = planner.plans[0].uav("uav_1").sensor_ids[0]
    bad = UavStatus(uav_id="uav_1", state=UavStatus.COLLECTING, battery_s=float("nan"), plan_id=0,
                    sensors_collected=[sensor, 4242], sensors_missed=[1], missed_reasons=[])
    bad.pose.position.x = float("inf")
    pub.publish(bad)
    assert ros_graph.spin_until(lambda: coordinator.latest["uav_1"].state == UavStatus.COLLECTING
                                and planner.latest_status["uav_1"].state == UavStatus.COLLECTING)
    for status in (coordinator.latest["uav_1"], planner.latest_status["uav_1"]):
        assert status.battery_s == 900.0 and status.pose.position.x == 150.0
        assert list(status.sensors_collected) == [sensor] and not status.sensors_missed
    assert coordinator.ledger.get(sensor).state == SensorState.COLLECTED


def test_a_uav_whose_every_status_is_refused_is_dropped_with_the_reason(ros_graph, planner, probe) -> None:
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("startup_timeout_s", value=1.0)]))
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=20)

    def refused_until_dropped() -> bool:
        pub.publish(UavStatus(uav_id="uav_1", state=42, battery_s=100.0))
        return "uav_1" in coordinator.dropped
    assert ros_graph.spin_until(refused_until_dropped, timeout=20)
    assert coordinator.dropped["uav_1"].startswith("every status refused for ")
    assert coordinator.dropped["uav_1"].endswith(": status of uav_1: unknown state 42")
    assert ros_graph.spin_until(lambda: {"uav_2", "uav_3"} <= set(coordinator.dropped))
    assert coordinator.dropped["uav_2"].startswith("never reported in ")


def test_a_nan_sensor_is_refused_and_later_replans_still_work(ros_graph, planner, probe) -> None:
    pub = probe.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, itf.SENSOR_UPDATES)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20)
    pub.publish(_added(501, float("nan"), 500.0))
    pub.publish(_added(502, 5000.0, 500.0))  # off the 2 km map
    ros_graph.spin_for(1.0)
    assert len(planner.plans) == 1 and not planner.added
    pub.publish(_added(503, 1000.0, 900.0))
    assert ros_graph.spin_until(lambda: len(planner.plans) == 2, timeout=10)
    assert [s.id for s in planner.added] == [503]
    assert 503 in planner.plans[1].visited_sensors or 503 in planner.plans[1].abandoned


def test_a_burst_of_sensor_updates_is_one_replan_and_none_is_lost(ros_graph, planner, probe) -> None:
    """1,000 ADDs published back to back: every one reaches the plan, in one or two re-plans."""
    pub = probe.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, itf.SENSOR_UPDATES)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20)
    ids = range(1000, 2000)
    for n, sid in enumerate(ids):
        pub.publish(_added(sid, 100.0 + (n % 40) * 45.0, 100.0 + (n // 40) * 70.0))
    assert ros_graph.spin_until(lambda: {s.id for s in planner.added} == set(ids), timeout=90), \
        f"{len(planner.added)} of {len(ids)} updates kept"
    # batched: one re-plan when the burst ends, or one per MAX_BURST_S (2 s) of a stream that a
    # loaded machine makes long; never one per message
    replans = len(planner.plans) - 1
    assert replans >= 1 and len(ids) / replans >= 50, f"{replans} re-plans for {len(ids)} updates"
    last = planner.plans[-1]
    assert set(ids) <= set(last.visited_sensors) | set(last.abandoned)


def test_a_sensor_replan_gives_nothing_to_a_dropped_uav(ros_graph, planner, probe) -> None:
    """A UAV dropped by the coordinator (e.g. killed: silent, no FAILED status) stays out."""
    response = _call(ros_graph, probe, Replan.Request(dropped_uav_ids=["uav_2"], reason="uav_2: silent"))
    assert response.success and not planner.plans[-1].uav("uav_2").alive
    pub = probe.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, itf.SENSOR_UPDATES)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20)
    pub.publish(_added(600, 1800.0, 300.0))  # next to uav_2's start
    assert ros_graph.spin_until(lambda: len(planner.plans) == 3, timeout=10)
    dead = planner.plans[-1].uav("uav_2")
    assert not dead.alive and not dead.stops


def test_replan_requests_name_known_ids(ros_graph, planner, probe) -> None:
    response = _call(ros_graph, probe, Replan.Request(collected_sensor_ids=[1, 4242, 77777]))
    assert not response.success and "collected_sensor_ids: unknown sensor id(s) [4242, 77777]" in response.message
    assert len(planner.plans) == 1
    refused = planner._refused
    negative = UavStatus(uav_id="uav_1", state=UavStatus.EN_ROUTE, battery_s=-5.0)  # the rest of it is used
    response = _call(ros_graph, probe, Replan.Request(uav_states=[negative]))
    assert response.success and planner._refused == refused + 1


def test_a_request_replans_only_when_the_plan_is_out_of_date(ros_graph, planner, probe) -> None:
    """Nothing new: the current plan stands. A dropped UAV stays out. A sensor read by another UAV,
    or a UAV short of battery for its route, does re-plan."""
    response = _call(ros_graph, probe, Replan.Request(reason="just because"))
    assert response.success and "nothing changed since plan 0" in response.message and response.plan.plan_id == 0
    assert _call(ros_graph, probe, Replan.Request(dropped_uav_ids=["uav_2"])).plan.plan_id == 1
    response = _call(ros_graph, probe, Replan.Request(dropped_uav_ids=[]))  # cannot bring uav_2 back
    assert "nothing changed since plan 1" in response.message and not planner.plans[-1].uav("uav_2").alive
    on_route = planner.plans[-1].uav("uav_1").sensor_ids[0]
    response = _call(ros_graph, probe, Replan.Request(collected_sensor_ids=[on_route]))
    assert response.plan.plan_id == 2 and on_route not in planner.plans[-1].visited_sensors
    uav_1 = planner.plans[-1].uav("uav_1")
    short = UavStatus(uav_id="uav_1", plan_id=2, state=UavStatus.EN_ROUTE, battery_s=30.0, current_waypoint=0)
    short.pose.position.x, short.pose.position.y = uav_1.start_x, uav_1.start_y
    response = _call(ros_graph, probe, Replan.Request(uav_states=[short]))
    assert response.plan.plan_id == 3 and not planner.plans[-1].uav("uav_1").stops


def test_a_flood_of_bad_statuses_writes_throttled_warnings(ros_graph, planner, probe, capfd) -> None:
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.SENSOR_UPDATES)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20)
    capfd.readouterr()
    for _ in range(200):
        for _ in range(10):
            pub.publish(UavStatus(uav_id="uav_3", state=UavStatus.EN_ROUTE, battery_s=100.0))
        ros_graph.spin_for(0.01)
    assert ros_graph.spin_until(lambda: planner._refused >= 200, timeout=20)
    lines = [line for line in capfd.readouterr().err.splitlines() if "ignoring status" in line]
    assert 1 <= len(lines) <= 25, len(lines)
    assert "inputs refused so far" in lines[-1]
