"""The field day's ``ros2 service call`` as docs/sitl.md writes it, run with the real ros2cli
against a MAVLink proxy (on the emulated autopilot) that waits on the dock after a sortie: refused
before the first landing, then it ends the turnaround and the vehicle takes off again."""

from __future__ import annotations

import subprocess

import pytest

from uav_fleet_msgs.msg import UavStatus

from ..nodes.test_uav_proxy import Harness, emulated_vehicle, free_udp_port, mavlink_proxy, route_msg
from .conftest import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CALL = "ros2 service call /uav_1/uav_proxy/confirm_swap std_srvs/srv/Trigger"


def call(ros2, ros_graph, line: str) -> str:
    """Run ``line`` in the shell while this process's graph spins (the proxy answers from it)."""
    proc = subprocess.Popen(["bash", "-c", line], env=ros2.env, cwd=ros2.cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert ros_graph.spin_until(lambda: proc.poll() is not None, timeout=120), f"{line}: still running"
    finally:
        proc.kill()
    out = proc.communicate()[0]
    assert proc.returncode == 0, f"{line}: exit {proc.returncode}\n{out[-2000:]}"
    return out


def test_ros2_service_call_confirms_the_swap_of_a_vehicle_waiting_on_the_dock(ros2, ros_graph) -> None:
    line = ros2.documented(CALL, ROOT / "docs" / "sitl.md")
    port = free_udp_port()
    h = ros_graph.add(Harness(ros_graph.context))
    mavlink_proxy(ros_graph, port, turnaround_battery_pct=100.0)  # its battery never gets back there
    emu = emulated_vehicle(port)
    done = (UavStatus.LANDED, UavStatus.FAILED, UavStatus.LOST)
    try:
        refused = call(ros2, ros_graph, line)
        assert "success=False" in refused and "no swap to confirm" in refused, refused
        h.route_pub.publish(route_msg(1))
        assert ros_graph.spin_until(lambda: h.state in done, 60.0), f"state {h.state}"
        assert h.status[-1].state == UavStatus.LANDED, h.status[-1].detail
        h.route_pub.publish(route_msg(2))
        assert ros_graph.spin_until(lambda: h.status[-1].plan_id == 2, 10.0)
        assert h.status[-1].detail.startswith("turnaround: battery"), h.status[-1].detail
        confirmed = call(ros2, ros_graph, line)
        assert "std_srvs.srv.Trigger_Response(success=True, message='uav_1: battery swap confirmed')" in confirmed, \
            confirmed
        assert ros_graph.spin_until(lambda: h.state == UavStatus.TAKING_OFF, 30.0), h.status[-1].detail
    finally:
        emu.stop()
