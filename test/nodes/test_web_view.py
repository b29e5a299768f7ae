"""web_view on a real DDS graph: latched state after late joins and restarts, and as an installed process."""

from __future__ import annotations

import asyncio
import re
import signal
import subprocess
from pathlib import Path

import aiohttp
from rclpy.parameter import Parameter

from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.web_view import WebViewNode

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


def _planner(graph) -> PlannerNode:
    return graph.add(PlannerNode(context=graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]))


def test_a_late_web_view_gets_the_latched_plan_and_a_restarted_planner_adds_no_event(ros_graph) -> None:
    planner = _planner(ros_graph)
    ros_graph.spin_for(0.3)
    web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0)]))
    view = web.view
    assert ros_graph.spin_until(lambda: view.progress["plan_id"] == 0 and len(view.routes) == 3 and view.cps, 10)
    assigned = {s["id"] for s in view.sensors.values() if s["s"] == "assigned"}
    assert assigned == set(planner.plans[0].visited_sensors)
    def mission_events() -> list[dict]:  # the restarted planner's start-up log lines aside
        return [e for e in view.events if e["kind"] != "log"]

    events = mission_events()
    ros_graph.remove(planner)
    _planner(ros_graph)  # same scenario and seed: plan 0 again, re-delivered on the latched topic
    ros_graph.spin_for(1.0)
    assert mission_events() == events, "a re-delivered plan is not a re-plan"
    assert {s["id"] for s in view.sensors.values() if s["s"] == "assigned"} == assigned


def test_a_web_view_in_a_fleet_namespace_shows_only_that_fleets_warnings(ros_graph) -> None:
    """Two fleets on one domain share /rosout and /diagnostics: the page of /fleetA shows the
    warnings of /fleetA's nodes, not those of /fleetB's."""
    from rclpy.node import Node

    web = ros_graph.add(WebViewNode(context=ros_graph.context, namespace="/fleetA", parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0)]))
    ours = ros_graph.add(Node("planner", namespace="/fleetA", context=ros_graph.context))
    theirs = ros_graph.add(Node("planner", namespace="/fleetB", context=ros_graph.context))

    def sources() -> set[str]:
        return {e["text"].split(":")[0] for e in web.view.events if e["kind"] == "log"}

    assert ros_graph.spin_until(lambda: web.count_publishers("/rosout") >= 3, 10)
    for i in range(50):  # until ours is shown (late /rosout discovery); theirs is sent just before each
        theirs.get_logger().warning(f"fleet B warning {i}")
        ours.get_logger().warning(f"fleet A warning {i}")
        if ros_graph.spin_until(lambda: "fleetA.planner" in sources(), 0.2):
            break
    ros_graph.spin_for(0.5)
    assert sources() == {"fleetA.planner"}, web.view.events


def test_the_campaign_status_is_shown(ros_graph) -> None:
    from rclpy.node import Node

    from uav_fleet_msgs.msg import CampaignStatus
    from uav_fleet_planner.nodes import interfaces as itf

    web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0)]))
    probe = ros_graph.add(Node("campaign_probe", context=ros_graph.context))
    probe.create_publisher(CampaignStatus, itf.FLEET_CAMPAIGN, itf.LATCHED).publish(CampaignStatus(sortie=2))
    assert ros_graph.spin_until(lambda: web.view.campaign and web.view.campaign["sortie"] == 2, timeout=10)


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([str(LIB / "web_view"), "--ros-args", "-p", f"scenario_file:={SCENARIO}", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _url(proc: subprocess.Popen) -> tuple[str, str]:
    """The URL web_view logs, and its output up to there."""
    lines = []
    for line in proc.stdout:
        lines.append(line)
        found = re.search(r"operator page at (http://\S+)", line)
        if found:
            return found.group(1), "".join(lines)
    raise AssertionError(f"web_view printed no URL (exit code {proc.wait()}): {''.join(lines)}")


async def _status(url: str) -> int:
    async with aiohttp.ClientSession() as session, session.get(url) as r:
        return r.status


def test_installed_web_view_serves_404s_refuses_a_used_port_and_warns_on_a_wide_host() -> None:
    proc = _start("-p", "port:=0", "-p", "host:=0.0.0.0")
    try:
        url, out = _url(proc)
        assert "host '0.0.0.0' is not loopback" in out, out
        port = int(url.rsplit(":", 1)[1].strip("/"))
        local = f"http://127.0.0.1:{port}/"
        assert asyncio.run(_status(local)) == 200
        assert asyncio.run(_status(local + "no/such/page")) == 404
        busy = _start("-p", f"port:={port}")
        out, _ = busy.communicate(timeout=60)
        assert busy.returncode == 2, out
        assert f"cannot listen on 127.0.0.1:{port}" in out and "Traceback" not in out, out
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0
