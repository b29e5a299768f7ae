"""The operator page's actions on a real graph: web_view's POST /action reaches a real uav_proxy's
~/confirm_swap (sim, and MAVLink against the emulated autopilot, where it ends the turnaround) and
its answer comes back over HTTP, in the page's events over /ws and in the log."""

from __future__ import annotations

import asyncio
import json
import re
import signal
import subprocess
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import aiohttp
import pytest
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from uav_fleet_planner.nodes.uav_proxy import UavProxyNode
from uav_fleet_planner.nodes.web_view import WebViewNode

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")
SERVICE = "/uav_1/uav_proxy/confirm_swap"
SIMULATED = "uav_1 is simulated: it recharges on the dock by itself, no swap to confirm"
ROSOUT = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


async def _act(url: str, bodies: list[dict]) -> tuple[list[tuple[int, dict]], list[dict]]:
    """With a page connected to /ws: POST each action (one answered 503 while web_view's client has
    not yet discovered the service is sent again, once answered); the answers, and the action
    events the page got."""
    answers: list[tuple[int, dict]] = []
    events: list[dict] = []
    async with aiohttp.ClientSession() as session, session.ws_connect(url + "ws") as ws:
        for body in bodies:
            for _ in range(100):
                async with session.post(url + "action", json=body) as r:
                    answer = (r.status, await r.json())
                if answer[0] != 503:
                    break
            answers.append(answer)
        while len(events) < len(answers):
            frame = json.loads((await ws.receive(timeout=10)).data)
            events += [e for e in frame.get("events", []) if e["kind"] == "action" and "no service" not in e["text"]]
    return answers, events


def _run(ros_graph, url: str, bodies: list[dict]):
    """Run the page's client in a thread while the graph spins; its result."""
    with ThreadPoolExecutor(1) as pool:
        done: Future = pool.submit(asyncio.run, _act(url, bodies))
        assert ros_graph.spin_until(done.done, timeout=60), "the page's actions got no answer"
        return done.result()


@pytest.fixture
def fleet(ros_graph):
    """(web_view factory, rosout lines of web_view): a sim uav_proxy for uav_1 on the graph."""
    ros_graph.add(UavProxyNode(context=ros_graph.context, namespace="/uav_1", parameter_overrides=[
        Parameter("uav_id", value="uav_1"), Parameter("scenario_file", value=SCENARIO)]))
    lines: list[str] = []
    probe = ros_graph.add(Node("rosout_probe", context=ros_graph.context))
    probe.create_subscription(Log, "/rosout", lambda m: m.name == "web_view" and lines.append(m.msg), ROSOUT)

    def web(**params) -> WebViewNode:
        return ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
            Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0),
            *(Parameter(k, value=v) for k, v in params.items())]))
    assert ros_graph.spin_until(lambda: any(n == SERVICE for n, _ in probe.get_service_names_and_types()), 20)
    return web, lines


def test_a_page_action_calls_the_proxys_confirm_swap_and_shows_its_answer(ros_graph, fleet) -> None:
    web_view, lines = fleet
    web = web_view()
    answers, events = _run(ros_graph, web.url, [{"action": "confirm_swap", "uav": "uav_1"}])
    assert answers == [(200, {"ok": False, "message": SIMULATED})], "the proxy's own answer, passed on"
    assert len(events) == 1 and events[0]["text"] == f"action confirm_swap for uav_1 from 127.0.0.1: not done: {SIMULATED}"
    assert events[0]["level"] == "warn" and events[0]["wall"] > 0
    assert ros_graph.spin_until(lambda: any(SIMULATED in ln and "wall clock" in ln and "(at T+" in ln for ln in lines)), lines
    assert web.desk.accepted >= 1 and web.desk.refused == 0


def test_with_a_token_required_a_missing_one_is_refused_and_logged_and_the_right_one_reaches_the_proxy(
        ros_graph, fleet) -> None:
    web_view, lines = fleet
    web = web_view(require_token=True)
    token = web.desk.gate.token
    assert ros_graph.spin_until(lambda: any(f"?token={token}" in ln for ln in lines)), "the token's URL is logged"
    answers, events = _run(ros_graph, web.url, [
        {"action": "confirm_swap", "uav": "uav_1"}, {"action": "confirm_swap", "uav": "uav_1", "token": token}])
    assert answers[0][0] == 403 and answers[0][1]["message"].startswith("no token"), answers
    assert answers[1] == (200, {"ok": False, "message": SIMULATED}), answers
    assert [e["level"] for e in events] == ["error", "warn"], events
    assert events[0]["text"].startswith("action confirm_swap for uav_1 from 127.0.0.1: refused: no token")
    assert ros_graph.spin_until(lambda: any("refused: no token" in ln and "wall clock" in ln for ln in lines))
    assert web.desk.refused == 1
    assert sum(f"?token={token}" in ln for ln in lines) == 1, "the token is logged once"


def test_an_action_for_a_uav_without_a_proxy_is_answered_no_service(ros_graph, fleet) -> None:
    web_view, _ = fleet
    web = web_view()

    async def post() -> tuple[int, dict]:
        async with aiohttp.ClientSession() as session, \
                session.post(web.url + "action", json={"action": "confirm_swap", "uav": "uav_2"}) as r:
            return r.status, await r.json()
    with ThreadPoolExecutor(1) as pool:
        done = pool.submit(asyncio.run, post())
        assert ros_graph.spin_until(done.done, timeout=20)
    status, body = done.result()
    assert status == 503 and body["message"] == \
        "no service /uav_2/uav_proxy/confirm_swap (is uav_2's uav_proxy running?)", body
    assert any(e["kind"] == "action" and "no service" in e["text"] for e in web.view.events)


def test_the_installed_web_view_beyond_loopback_logs_its_token_once_and_acts_only_with_it(ros_graph, fleet) -> None:
    """The installed process (on rclpy's EventsExecutor) bound to 0.0.0.0, reached on 127.0.0.1."""
    proc = subprocess.Popen([str(LIB / "web_view"), "--ros-args", "-p", f"scenario_file:={SCENARIO}",
                             "-p", "port:=0", "-p", "host:=0.0.0.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:
            found = re.search(r"operator page at http://0\.0\.0\.0:(\d+)/ \(actions need its token: "
                              r"http://0\.0\.0\.0:\1/\?token=([\w-]+)\)", line)
            if found:
                break
        else:
            raise AssertionError(f"no URL with a token logged (exit code {proc.wait()})")
        port, token = found.groups()
        answers, events = _run(ros_graph, f"http://127.0.0.1:{port}/", [
            {"action": "confirm_swap", "uav": "uav_1", "token": ("y" if token[0] == "x" else "x") + token[1:]},
            {"action": "confirm_swap", "uav": "uav_1", "token": token}])
        assert answers[0][0] == 403 and answers[0][1]["message"].startswith("wrong token"), answers
        assert answers[1] == (200, {"ok": False, "message": SIMULATED}), answers
        assert [e["level"] for e in events] == ["error", "warn"], events
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, out
    assert token not in out, "the token is logged once, at start-up"
    assert re.search(r"action confirm_swap for uav_1 from 127\.0\.0\.1: refused: wrong token.*wall clock", out), out
    assert re.search(r"action confirm_swap for uav_1 from 127\.0\.0\.1: not done: uav_1 is simulated.*wall clock",
                     out), out


def test_a_service_that_does_not_answer_is_answered_504_after_action_timeout_s(ros_graph) -> None:
    from std_srvs.srv import Trigger

    silent = Node("uav_proxy", namespace="/uav_3", context=ros_graph.context)  # on the graph, never spun
    silent.create_service(Trigger, "~/confirm_swap", lambda request, response: response)
    try:
        web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
            Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0),
            Parameter("action_timeout_s", value=0.5)]))
        answers, events = _run(ros_graph, web.url, [{"action": "confirm_swap", "uav": "uav_3"}])
    finally:
        silent.destroy_node()
    assert answers == [(504, {"ok": False, "message": "no answer from /uav_3/uav_proxy/confirm_swap within 0.5 s"})]
    assert events[0]["level"] == "error" and events[0]["text"].endswith("within 0.5 s"), events


def test_the_pages_action_ends_a_mavlink_vehicles_turnaround_and_it_takes_off_for_the_next_sortie(ros_graph) -> None:
    """A MAVLink proxy against the emulated autopilot: after a sortie the vehicle waits on the dock
    (its battery never back at turnaround_battery_pct 100) until the page's action confirms the swap."""
    from uav_fleet_msgs.msg import UavStatus

    from .test_uav_proxy import FIXTURE, Harness, emulated_vehicle, free_udp_port, mavlink_proxy, route_msg

    port = free_udp_port()
    h = ros_graph.add(Harness(ros_graph.context))
    mavlink_proxy(ros_graph, port, turnaround_battery_pct=100.0)
    web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=str(FIXTURE)), Parameter("port", value=0)]))
    emu = emulated_vehicle(port)
    done = (UavStatus.LANDED, UavStatus.FAILED, UavStatus.LOST)
    try:
        h.route_pub.publish(route_msg(1))
        assert ros_graph.spin_until(lambda: h.state in done, 40.0), f"state {h.state}"
        assert h.status[-1].state == UavStatus.LANDED, h.status[-1].detail
        h.route_pub.publish(route_msg(2))

        def waiting() -> bool:  # what shows the page's button
            u = web.view.uavs.get("uav_1", {})
            return u.get("plan_id") == 2 and u.get("detail", "").startswith("turnaround:")
        assert ros_graph.spin_until(waiting, 10.0), web.view.uavs.get("uav_1")
        answers, events = _run(ros_graph, web.url, [{"action": "confirm_swap", "uav": "uav_1"}])
        assert answers == [(200, {"ok": True, "message": "uav_1: battery swap confirmed"})], answers
        assert events[0]["level"] == "info" and events[0]["text"] == \
            "action confirm_swap for uav_1 from 127.0.0.1: uav_1: battery swap confirmed", events
        assert ros_graph.spin_until(lambda: h.state == UavStatus.TAKING_OFF, 20.0), h.status[-1].detail
    finally:
        emu.stop()
