"""Whole missions on a real DDS graph: planner, sim proxies, coordinator, in one executor."""

from __future__ import annotations

import math
from pathlib import Path

from rclpy.node import Node

from uav_fleet_msgs.msg import FleetPlan, MissionProgress, SensorState, UavStatus
from uav_fleet_msgs.srv import Replan
from uav_fleet_planner.core.vehicle import TERMINAL_STATES, VehicleState
from uav_fleet_planner.demo import MissionRecorder, mission_nodes, run_mission
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")
TIME_SCALE = 100.0


def _landed_within_battery(result, uav_ids) -> None:
    scenario = result.scenario
    for uav_id in uav_ids:
        s = result.statuses[uav_id]
        uav = scenario.uav(uav_id)
        assert s.state == UavStatus.LANDED, (uav_id, s.state, s.detail)
        assert math.hypot(s.pose.position.x - scenario.dock_x, s.pose.position.y - scenario.dock_y) < 1.0
        assert s.battery_s >= uav.reserve_s - 1e-6, (uav_id, s.battery_s)


def _log_resolution_s(samples: list) -> float:
    """How far the flight log's take-off and landing may be from the vehicle's: the status gaps
    before the first sample off IDLE and before the first terminal one (statuses come at
    ``status_rate_hz``, more sparsely on a loaded machine), plus a second."""
    start = next(i for i, x in enumerate(samples) if x.state is not VehicleState.IDLE)
    end = next(i for i in range(start, len(samples)) if samples[i].state in TERMINAL_STATES)
    return sum(samples[i].t - samples[i - 1].t for i in (start, end) if i > 0) + 1.0


def _no_sensor_lost(progress: MissionProgress) -> None:
    assert progress.finished and progress.pending == 0 and progress.assigned == 0
    for row in progress.sensors:
        assert row.state in (SensorState.COLLECTED, SensorState.ABANDONED)
        if row.state == SensorState.ABANDONED:
            assert row.reason, f"sensor {row.sensor_id} abandoned without a reason"


def test_full_mission_lands_every_uav_and_flies_the_plan(ros_context) -> None:
    result = run_mission(ros_context, SCENARIO, TIME_SCALE, planner_params={"generations": 20})
    assert result.finished, "mission did not finish"
    ids = [u.id for u in result.scenario.uavs]
    _landed_within_battery(result, ids)
    _no_sensor_lost(result.progress)
    plan = result.plans[0]
    assert len(result.plans) == 1, "no re-plan expected without faults"
    flown = {m.uav_id: m for m in result.flown.uavs}
    for u in plan.uavs:
        tolerance = _log_resolution_s(result.log.track(u.uav_id))
        assert flown[u.uav_id].visited_sensors == len(u.sensor_ids)
        assert abs(flown[u.uav_id].operation_duration_s - u.duration_s) <= tolerance, (u.uav_id, tolerance)
        assert flown[u.uav_id].time_violation_s <= tolerance
    assert result.progress.collected == len(plan.visited_sensors)


def test_uav_dropping_out_has_its_sensors_reassigned_and_none_lost(ros_context) -> None:
    result = run_mission(ros_context, SCENARIO, TIME_SCALE, faults={"uav_2": {"fail_at_s": 120.0}},
                         planner_params={"generations": 20})
    assert result.finished
    assert list(result.progress.dropped_uavs) == ["uav_2"]
    assert len(result.plans) >= 2 and not result.plans[-1].uav("uav_2").alive
    failed = result.statuses["uav_2"]
    assert failed.state == UavStatus.FAILED
    orphans = set(result.plans[0].uav("uav_2").sensor_ids) - set(failed.sensors_collected)
    assert orphans, "the failure should leave uav_2 sensors unread"
    survivors_route = {s for u in result.plans[-1].uavs if u.alive for s in u.sensor_ids}
    assert orphans <= survivors_route | set(result.plans[-1].abandoned)
    _landed_within_battery(result, ["uav_1", "uav_3"])
    _no_sensor_lost(result.progress)
    rows = {r.sensor_id: r for r in result.progress.sensors}
    assert all(rows[s].state == SensorState.COLLECTED and rows[s].uav_id != "uav_2" for s in orphans & survivors_route)
    assert result.replan_latency_s, "no re-plan was seen after the drop-out"


def test_late_joining_subscriber_gets_the_current_plan(ros_graph) -> None:
    from rclpy.parameter import Parameter

    ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]))
    ros_graph.spin_for(0.5)
    late = ros_graph.add(Node("late_joiner", context=ros_graph.context))
    got: list[FleetPlan] = []
    late.create_subscription(FleetPlan, itf.FLEET_PLAN, got.append, itf.LATCHED)
    assert ros_graph.spin_until(lambda: got, timeout=10)
    assert got[0].plan_id == 0 and len(got[0].routes) == 3


def test_malformed_messages_and_unknown_ids_are_rejected_without_a_crash(ros_graph) -> None:
    from rclpy.parameter import Parameter

    params = [Parameter("scenario_file", value=SCENARIO)]
    planner = ros_graph.add(PlannerNode(context=ros_graph.context,
                                        parameter_overrides=params + [Parameter("generations", value=5)]))
    # no proxies here: a UAV that never reports must not be dropped (and re-planned) meanwhile
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=params + [
        Parameter("startup_timeout_s", value=3600.0), Parameter("status_timeout_s", value=3600.0)]))
    probe = ros_graph.add(Node("probe", context=ros_graph.context))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=10)
    before = coordinator.ledger.counts()
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    # a full battery (endurance_s): no short-battery re-plan, whenever the status comes
    bad_pose = UavStatus(uav_id="uav_1", state=UavStatus.EN_ROUTE, battery_s=1200.0, sensors_collected=[1])
    bad_pose.pose.position.x = float("nan")
    ros_graph.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=20)
    for msg in (bad_pose, UavStatus(uav_id="uav_9", state=UavStatus.EN_ROUTE, sensors_collected=[1]),
                UavStatus(uav_id="uav_1", state=42), UavStatus(uav_id="uav_1", sensors_collected=[9999])):
        pub.publish(msg)
    ros_graph.spin_until(lambda: coordinator.ledger.get(1).state == SensorState.COLLECTED, timeout=5)
    ros_graph.spin_for(0.5)
    # a NaN pose leaves the rest of its status in use (sensor 1 read); nothing else counts
    assert coordinator.ledger.get(1).state == SensorState.COLLECTED and coordinator.ledger.get(1).uav_id == "uav_1"
    after = coordinator.ledger.counts()
    assert after["collected"] == before["collected"] + 1 and after["abandoned"] == before["abandoned"]
    assert "uav_9" not in coordinator.latest
    assert "uav_1" not in planner.latest_status or planner.latest_status["uav_1"].state != 42
    client = probe.create_client(Replan, itf.REPLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=5)
    future = client.call_async(Replan.Request(dropped_uav_ids=["uav_9"]))
    assert ros_graph.spin_until(future.done, timeout=10)
    assert not future.result().success and "uav_9" in future.result().message
    assert len(planner.plans) == 1


def test_coordinator_rebuilds_its_state_after_a_restart(ros_graph) -> None:
    nodes = mission_nodes(ros_graph.context, SCENARIO, TIME_SCALE, planner_params={"generations": 20})
    for n in nodes:
        ros_graph.add(n)
    coordinator = next(n for n in nodes if isinstance(n, CoordinatorNode))
    recorder = nodes[-1]
    assert isinstance(recorder, MissionRecorder)
    assert ros_graph.spin_until(lambda: coordinator.ledger.counts()["collected"] >= 5, timeout=60)
    ros_graph.remove(coordinator)
    from rclpy.parameter import Parameter

    reborn = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("scenario_file", value=SCENARIO)]))
    assert ros_graph.spin_until(lambda: reborn.ledger.plan_id == 0 and reborn.ledger.counts()["collected"] >= 5,
                                timeout=10)
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    final = recorder.progress
    _no_sensor_lost(final)
    planned = sum(len(w.sensor_ids) for r in recorder.plans[-1].routes for w in r.waypoints)
    assert final.collected == planned


def test_sensor_updates_trigger_a_replan(ros_graph) -> None:
    from rclpy.parameter import Parameter

    from uav_fleet_msgs.msg import SensorNetworkUpdate, SensorNode

    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]))
    probe = ros_graph.add(Node("updates_probe", context=ros_graph.context))
    pub = probe.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, 10)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20)
    victim = planner.plans[0].uavs[0].sensor_ids[0]
    pub.publish(SensorNetworkUpdate(event=SensorNetworkUpdate.DIED, sensor=SensorNode(id=victim)))
    assert ros_graph.spin_until(lambda: len(planner.plans) == 2, timeout=10)
    assert planner.plans[1].abandoned.get(victim) == "sensor dead"
    newcomer = SensorNode(id=500, priority=90.0, buffer_fill=0.5, residual_energy=1.0, alive=True)
    newcomer.position.x, newcomer.position.y = 1000.0, 900.0
    pub.publish(SensorNetworkUpdate(event=SensorNetworkUpdate.ADDED, sensor=newcomer))
    pub.publish(SensorNetworkUpdate(event=SensorNetworkUpdate.DIED, sensor=SensorNode(id=4242)))  # unknown
    assert ros_graph.spin_until(lambda: len(planner.plans) == 3, timeout=10)
    ros_graph.spin_for(0.3)
    assert len(planner.plans) == 3, "an unknown sensor id must not re-plan"
    assert 500 in planner.plans[2].visited_sensors or 500 in planner.plans[2].abandoned


def test_planner_node_gives_the_same_plan_for_the_same_seed(ros_graph) -> None:
    from rclpy.parameter import Parameter

    def routes(seed: int) -> list[list[int]]:
        node = PlannerNode(context=ros_graph.context, parameter_overrides=[
            Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5),
            Parameter("time_limit_s", value=120.0), Parameter("seed", value=seed)])
        try:
            plan = node.plans[0]
            assert plan.history and len(plan.history) == 6  # generation 0 + 5: ended by generations
            return [u.sensor_ids for u in plan.uavs]
        finally:
            node.destroy_node()

    assert routes(3) == routes(3)
