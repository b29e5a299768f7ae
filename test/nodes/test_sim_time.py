"""ClockWatch: a node on simulated time warns when no /clock arrives, and only then."""

from __future__ import annotations

import threading
import time

from rclpy.executors import SingleThreadedExecutor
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


def test_no_warning_when_busy_at_start_then_the_clock_arrives(ros_graph) -> None:
    """A node that blocks its executor for longer than ``wait_s`` right after start (as the planner's
    first plan does) while sim_clock publishes elsewhere: the queued clock is taken, no warning."""
    clock_node = SimClockNode(context=ros_graph.context)
    clock_exec = SingleThreadedExecutor(context=ros_graph.context)
    clock_exec.add_node(clock_node)
    threading.Thread(target=clock_exec.spin, daemon=True).start()
    try:
        busy = ros_graph.add(Node("busy", context=ros_graph.context, parameter_overrides=SIM))
        watch = ClockWatch(busy, wait_s=0.5)
        time.sleep(1.5)  # the first plan: the executor is blocked for three times wait_s
        assert ros_graph.spin_until(lambda: busy.get_clock().now().nanoseconds > 0, timeout=5.0)
        ros_graph.spin_for(1.0)
        assert not watch.warned
    finally:
        clock_exec.shutdown(timeout_sec=1.0)
        clock_node.destroy_node()
