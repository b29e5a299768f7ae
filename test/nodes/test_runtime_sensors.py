"""Sensors that change at run time on a live graph: an ADDED sensor is read by a sim proxy, and a
read that fails leaves its sensor to a re-plan (issue 8, smallest size that shows it)."""

from __future__ import annotations

from dataclasses import replace

from rclpy.node import Node

from uav_fleet_msgs.msg import SensorNetworkUpdate, SensorNode
from uav_fleet_planner.core.mission.ledger import SensorState as Ledger
from uav_fleet_planner.nodes import interfaces as itf

from .test_mission import _no_sensor_lost
from .test_restarts import _collected_once, _graph

NEW_ID = 5001


def _added(sensor_id: int, x: float, y: float) -> SensorNetworkUpdate:
    sensor = SensorNode(id=sensor_id, priority=100.0, buffer_fill=0.5, residual_energy=1.0, alive=True)
    sensor.position.x, sensor.position.y = x, y
    return SensorNetworkUpdate(event=SensorNetworkUpdate.ADDED, sensor=sensor)


def test_a_sensor_added_mid_mission_is_read_by_a_sim_proxy(ros_graph) -> None:
    """ADD one sensor beside the dock once the UAVs fly: the re-plan puts it on a route, that sim
    proxy reads it (it joined its simulated field through /fleet/network), and the coordinator's
    ledger and upload records say collected."""
    g = _graph(ros_graph)
    coordinator, recorder = g["coordinator"], g["recorder"]
    probe = ros_graph.add(Node("add_probe", context=ros_graph.context))
    pub = probe.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, itf.SENSOR_UPDATES)
    assert ros_graph.spin_until(lambda: coordinator.ledger.counts()["collected"] >= 1, timeout=60)
    pub.publish(_added(NEW_ID, 1000.0, 960.0))
    assert ros_graph.spin_until(lambda: any(NEW_ID in u.sensor_ids for u in g["planner"].plans[-1].uavs),
                                timeout=20), "the re-plan left the new sensor off every route"
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    record = coordinator.ledger.get(NEW_ID)
    assert record.state == Ledger.COLLECTED, record
    assert _collected_once(recorder)[NEW_ID] == record.uav_id
    assert NEW_ID in g[record.uav_id].backend.field
    uploads = {u.sensor_id: u for u in coordinator.store.uploads()}
    assert uploads[NEW_ID].uav_id == record.uav_id and uploads[NEW_ID].data_bytes > 0


def test_a_failed_read_is_replanned_not_left_to_the_mission_end(ros_graph) -> None:
    """A sensor that does not answer uav_1 (dead in its simulated field only) goes back to the
    re-plan: it ends collected by someone, or abandoned with the true reason, never "mission ended"."""
    g = _graph(ros_graph)
    coordinator, recorder, planner = g["coordinator"], g["recorder"], g["planner"]
    assert ros_graph.spin_until(lambda: coordinator.ledger.counts()["collected"] >= 1, timeout=60)
    # a sensor in the middle of what uav_1 has left: the miss comes while the others still fly, so
    # the re-plan can give it to one of them (the last one on the route races their landing)
    left = [s for s in planner.plans[-1].uav("uav_1").sensor_ids if coordinator.ledger.get(s).state == Ledger.ASSIGNED]
    victim = left[len(left) // 2]
    field = g["uav_1"].backend.field
    field.update(replace(field.sensor(victim), alive=False))
    plans_before = len(planner.plans)
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    record = coordinator.ledger.get(victim)
    assert record.state in (Ledger.COLLECTED, Ledger.ABANDONED), record
    assert "mission ended" not in record.reason, record
    assert "missed by uav_1" in record.note, record
    assert len(planner.plans) > plans_before, "the miss was not re-planned"
    if record.state == Ledger.ABANDONED:
        assert record.reason.startswith("not read") or record.reason in planner.plans[-1].abandoned.values(), record


def test_a_sensor_read_by_another_live_uav_is_replanned_off_its_owners_route(ros_graph) -> None:
    """uav_1 reports reading a sensor that the plan gives to uav_2 (a re-plan came while it was
    reading): the coordinator has it re-planned, and uav_2's new route no longer holds it."""
    from rclpy.parameter import Parameter

    from uav_fleet_msgs.msg import UavStatus
    from uav_fleet_planner.nodes.coordinator import CoordinatorNode
    from uav_fleet_planner.nodes.planner import PlannerNode

    from .test_mission import SCENARIO

    params = [Parameter("scenario_file", value=SCENARIO)]
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=params + [
        Parameter("generations", value=5), Parameter("replan_time_limit_s", value=0.3)]))
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=params))
    probe = ros_graph.add(Node("reader_probe", context=ros_graph.context))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=10)
    theirs = planner.plans[0].uav("uav_2").sensor_ids[-1]
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=5)
    status = UavStatus(uav_id="uav_1", plan_id=0, state=UavStatus.EN_ROUTE, battery_s=1000.0, current_waypoint=0,
                       sensors_collected=[theirs])
    status.pose.position.x, status.pose.position.y = 100.0, 100.0
    assert ros_graph.spin_until(lambda: (pub.publish(status), len(planner.plans) >= 2)[1], timeout=15)
    assert theirs not in planner.plans[-1].uav("uav_2").sensor_ids
    assert coordinator.ledger.get(theirs).uav_id == "uav_1"


def _planner_coordinator_and_probe(ros_graph):
    """A planner and a coordinator on the test scenario (nobody is dropped: long timeouts) with
    plan 0 applied, and a bare node to publish from."""
    from rclpy.parameter import Parameter

    from uav_fleet_planner.nodes.coordinator import CoordinatorNode
    from uav_fleet_planner.nodes.planner import PlannerNode

    from .test_mission import SCENARIO

    params = [Parameter("scenario_file", value=SCENARIO)]
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=params + [
        Parameter("generations", value=5), Parameter("replan_time_limit_s", value=0.3)]))
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=params + [
        Parameter("status_timeout_s", value=120.0), Parameter("startup_timeout_s", value=120.0)]))  # nobody drops
    probe = ros_graph.add(Node("race_probe", context=ros_graph.context))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=20)
    return planner, coordinator, probe


def test_a_plan_giving_a_sensor_already_read_to_another_uav_is_replanned(ros_graph) -> None:
    """uav_1 reads a sensor of its route; a plan made from older statuses then gives it to uav_2 (the
    race of a re-plan: in the fault campaign uav_4 read sensor 96 again): the coordinator has it
    re-planned at once, and uav_2's next route no longer holds it."""
    from uav_fleet_msgs.msg import FleetPlan, UavStatus

    planner, coordinator, probe = _planner_coordinator_and_probe(ros_graph)
    mine = planner.plans[0].uav("uav_1").sensor_ids[0]
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=20)
    status = UavStatus(uav_id="uav_1", plan_id=0, state=UavStatus.EN_ROUTE, battery_s=1000.0, current_waypoint=1,
                       sensors_collected=[mine])
    status.pose.position.x, status.pose.position.y = 100.0, 100.0
    assert ros_graph.spin_until(lambda: (pub.publish(status), coordinator.ledger.get(mine).state == Ledger.COLLECTED)[1],
                                timeout=10)
    late = itf.fleet_plan_msg(planner.scenario, planner.plans[0], probe.get_clock().now().to_msg())
    late.plan_id = 1
    one, two = (next(r for r in late.routes if r.uav_id == u) for u in ("uav_1", "uav_2"))
    one.uav_id, two.uav_id = "uav_2", "uav_1"  # uav_1's stops, its sensor read already among them, to uav_2
    probe.create_publisher(FleetPlan, itf.FLEET_PLAN, itf.LATCHED).publish(late)
    assert ros_graph.spin_until(lambda: planner.plans[-1].plan_id >= 2, timeout=20), "not re-planned"
    assert mine not in planner.plans[-1].uav("uav_2").sensor_ids
    assert coordinator.ledger.get(mine).uav_id == "uav_1"


def test_an_upload_report_of_a_sensor_assigned_to_another_uav_is_replanned(ros_graph) -> None:
    """uav_1's sensor_data reports a sensor that the plan gives uav_2, before any status says so
    (the order they arrived in the fault campaign's fallback row, where uav_1 then read sensor 27
    again): the coordinator has it re-planned, and uav_2's next route no longer holds it."""
    from uav_fleet_msgs.msg import SensorData

    planner, coordinator, probe = _planner_coordinator_and_probe(ros_graph)
    theirs = planner.plans[0].uav("uav_2").sensor_ids[0]
    pub = probe.create_publisher(SensorData, itf.uav_topic("uav_1", "sensor_data"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 1, timeout=20)
    data = SensorData(uav_id="uav_1", sensor_id=theirs, ok=True, data_bytes=1000, upload_s=1.0)
    assert ros_graph.spin_until(lambda: (pub.publish(data), coordinator.ledger.get(theirs).state == Ledger.COLLECTED)[1],
                                timeout=10)
    assert ros_graph.spin_until(lambda: planner.plans[-1].plan_id >= 1, timeout=20), "not re-planned"
    assert theirs not in planner.plans[-1].uav("uav_2").sensor_ids
    assert coordinator.ledger.get(theirs).uav_id == "uav_1"
