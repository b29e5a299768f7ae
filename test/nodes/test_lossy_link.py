"""A healthy UAV behind a lossy link stays in the mission; a dead one is still dropped at once.

40 % of the packets on loopback are dropped with ``iptables -m statistic``, only inside a network
namespace this test creates (``unshare -n``, see ``lossy_link.py``); DDS runs over UDPv4 there.
The UAV the fault campaign lost at 40 % was dropped as "never reported" before the first plan:
discovery under that loss took longer than the start-up timeout.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

from .test_mission import SCENARIO

HELPER = Path(__file__).with_name("lossy_link.py")


def _run(loss: float, seconds: float) -> dict:
    if shutil.which("iptables") is None or shutil.which("unshare") is None:
        pytest.fail("this test needs iptables and unshare (root): apt-get install iptables util-linux")
    done = subprocess.run(["unshare", "-n", "sh", "-c", 'ip link set lo up && exec "$@"', "lossy",
                           sys.executable, str(HELPER), "--loss", str(loss), "--seconds", str(seconds)],
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_forty_percent_loss_drops_no_healthy_uav_and_a_dead_one_goes_fast() -> None:
    """Started behind 40 % loss (discovery then takes seconds: longer than startup_timeout_s 3 s
    in most runs, which dropped the UAV before any plan), 8 s of loss at 10 Hz with
    status_timeout_s 1.5: nobody is dropped. A proxy stopped for 1 s is reported degraded (WARN)
    and kept; a proxy killed -9 is dropped within the timeout plus two checks."""
    r = _run(0.40, 8.0)
    assert r["all_heard"], r
    assert r["dropped_under_loss"] == {}, r
    assert all(2 not in levels for levels in r["levels_under_loss"].values()), r
    assert 1 in r["levels_after_freeze"] and r["dropped_after_freeze"] == {}, r
    assert r["drop_after_kill_s"] is not None and r["drop_after_kill_s"] < 1.5 + 0.5, r
    assert "silent" in r["reason"], r


def test_the_start_up_timeout_counts_from_the_first_plan(ros_graph) -> None:
    """No UAV is dropped as "never reported" while there is no plan (nobody flies yet); once the
    plan is out, the UAVs still unheard after startup_timeout_s are dropped, the one heard is not."""
    # status_timeout_s: uav_1 stays heard while the planner's constructor makes plan 0 on this executor
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("startup_timeout_s", value=1.0),
        Parameter("status_timeout_s", value=60.0)]))
    ros_graph.add(UavProxyNode(context=ros_graph.context, namespace="uav_1", parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("uav_id", value="uav_1")]))
    ros_graph.spin_for(2.5)
    assert coordinator.dropped == {} and coordinator.ledger.plan_id == -1
    ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]))
    assert ros_graph.spin_until(lambda: {"uav_2", "uav_3"} <= set(coordinator.dropped), timeout=15)
    assert "uav_1" not in coordinator.dropped
    assert coordinator.dropped["uav_2"].startswith("never reported")
