"""ClockWatch: a node on simulated time warns when no /clock arrives, and only then."""

from __future__ import annotations

from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_fleet_planner.nodes.sim_clock import SimClockNode
from uav_fleet_planner.nodes.sim_time import ClockWatch

SIM = [Parameter("use_sim_time", value=True)]


def test_warns_when_use_sim_time_is_on_and_no_clock_arrives(ros_graph) -> None:
    node = ros_graph.add(Node("lonely", context=ros_graph.context, parameter_overrides=SIM))
    watch = ClockWatch(node, wait_s=0.3)
    assert ros_graph.spin_until(lambda: watch.warned, timeout=5.0)


def test_silent_with_a_clock_or_on_wall_time(ros_graph) -> None:
    ros_graph.add(SimClockNode(context=ros_graph.context))
    timed = ros_graph.add(Node("timed", context=ros_graph.context, parameter_overrides=SIM))
    wall = ros_graph.add(Node("wall", context=ros_graph.context))
    watches = [ClockWatch(timed, wait_s=0.5), ClockWatch(wall, wait_s=0.5)]
    assert ros_graph.spin_until(lambda: timed.get_clock().now().nanoseconds > 0, timeout=5.0)
    ros_graph.spin_for(1.0)
    assert not any(w.warned for w in watches)
    assert watches[1]._timer is None  # wall time: nothing to watch
