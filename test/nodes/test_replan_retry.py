"""A re-plan request sent to a planner killed -9 is asked again as soon as the restarted planner
is heard, not after ``planner_timeout_s`` (issue 8: the fault campaign's "kill -9 planner +
restart, then uav_3 fails" lost 5 s wall, 1,700 simulated seconds of battery, that way)."""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import UavStatus
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode

from .test_mission import SCENARIO

PLANNER = Path(__file__).resolve().parents[2] / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner" / "planner"


def _planner() -> subprocess.Popen:
    return subprocess.Popen([str(PLANNER), "--ros-args", "-p", f"scenario_file:={SCENARIO}", "-p", "generations:=5"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_a_replan_lost_with_a_killed_planner_is_asked_again_when_its_successor_is_heard(ros_graph) -> None:
    """Plan 0 from planner A; A is killed -9; uav_1 reports FAILED, so the coordinator asks for a
    re-plan while A's service still looks ready; planner B resumes the mission: its heartbeat
    makes the coordinator ask again, and plan 1 arrives long before planner_timeout_s (60 s)."""
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("planner_timeout_s", value=60.0)]))
    probe = ros_graph.add(Node("retry_probe", context=ros_graph.context))
    status = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    first, second = _planner(), None
    try:
        assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=60)
        first.send_signal(signal.SIGKILL)
        first.wait()
        failed = UavStatus(uav_id="uav_1", state=UavStatus.FAILED, battery_s=500.0, plan_id=0, detail="test")
        assert ros_graph.spin_until(lambda: status.get_subscription_count() > 0, timeout=5)
        assert ros_graph.spin_until(lambda: (status.publish(failed), coordinator._replan_future is not None)[1],
                                    timeout=10), "the coordinator did not ask A's (stale) service"
        second = _planner()
        # long before planner_timeout_s: asked again on B's heartbeat, not after A's request timed out
        assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id >= 1, timeout=45)
        assert "uav_1" in coordinator.dropped
    finally:
        for p in (first, second):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
                p.wait(15)
