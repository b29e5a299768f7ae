"""A UAV that reports FAILED is dropped and re-planned when its status arrives, not at the
coordinator's next check tick (``scripts/replan_latency.py`` measures the whole path at scale)."""

from __future__ import annotations

from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import FleetPlan, UavStatus
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


def test_a_failed_status_is_re_planned_without_a_check_tick(ros_graph) -> None:
    """With the coordinator's periodic check stopped, the FAILED status alone brings the new plan."""
    ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5),
        Parameter("replan_time_limit_s", value=0.3)]))
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("check_rate_hz", value=0.1)]))
    probe = ros_graph.add(Node("failure_probe", context=ros_graph.context))
    plans: list[int] = []
    probe.create_subscription(FleetPlan, itf.FLEET_PLAN, lambda m: plans.append(m.plan_id), itf.LATCHED)
    pub = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0 and pub.get_subscription_count() >= 2,
                                timeout=10)
    # the periodic check (every 10 s) stops here: what follows is the status's own doing
    (check_tick,) = [t for t in coordinator.timers if t.timer_period_ns == 10 * 10**9]
    check_tick.cancel()
    failed = UavStatus(uav_id="uav_1", plan_id=0, state=UavStatus.FAILED, battery_s=500.0, current_waypoint=0,
                       detail="motor failure")
    pub.publish(failed)
    assert ros_graph.spin_until(lambda: 1 in plans, timeout=30), "no re-plan after the FAILED status"
    assert "uav_1" in coordinator.dropped
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 1, timeout=20)  # the service's answer
