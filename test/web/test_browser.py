"""The operator page in a real headless chromium while a short mission flies (one UAV failing)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from rclpy.parameter import Parameter

from uav_fleet_planner.demo import mission_nodes
from uav_fleet_planner.nodes.web_view import WebViewNode

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml")
SCREENSHOT = ROOT / "out" / "web_view.png"


def _wait_page(graph, browser, expression: str, timeout: float = 30.0):
    """Spin the graph until the page's ``expression`` is truthy; returns its value (or the last falsy one)."""
    deadline = time.monotonic() + timeout
    value = None
    while time.monotonic() < deadline:
        value = browser.js(expression)
        if value:
            return value
        graph.spin_for(0.1)
    return value


UAV_1 = "(() => { const m = document.getElementById('uav-uav_1'); return m && [m.dataset.x, m.dataset.y]; })()"
COLLECTED = "document.querySelectorAll('#sensors circle[data-state=collected]').length"
DROPOUT = "[...document.querySelectorAll('#events li')].map(li => li.textContent).find(t => t.includes('uav_2 dropped out'))"


def test_page_follows_a_mission_with_a_dropout_and_survives_a_reload(ros_graph, browser) -> None:
    t0 = time.monotonic()
    sim = [Parameter("use_sim_time", value=True), Parameter("scenario_file", value=SCENARIO)]
    web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=sim + [Parameter("port", value=0)]))
    browser.open(web.url)
    nodes = mission_nodes(ros_graph.context, SCENARIO, time_scale=60.0, faults={"uav_2": {"fail_at_s": 150.0}},
                          planner_params={"time_limit_s": 10.0, "generations": 10})  # ended by generations
    for n in nodes:
        ros_graph.add(n)
    recorder = nodes[-1]
    assert _wait_page(ros_graph, browser, "document.querySelectorAll('#sensors circle').length === 30"), \
        "the page never drew the 30 sensors"
    assert _wait_page(ros_graph, browser, "document.querySelectorAll('#routes polyline').length === 3"), \
        web.view.routes

    first = _wait_page(ros_graph, browser, UAV_1, timeout=20)
    assert first, "uav_1 never appeared on the map"
    moved = _wait_page(ros_graph, browser, f"(() => {{ const p = {UAV_1}; return p && p.join() !== {json.dumps(first)}.join() && p; }})()",
                       timeout=10)
    assert moved, f"uav_1 stayed at {first}"

    assert _wait_page(ros_graph, browser, COLLECTED, timeout=30), "no sensor turned collected on the page"
    dropout = _wait_page(ros_graph, browser, DROPOUT, timeout=30)
    assert dropout and "FAILED" in dropout, dropout
    assert _wait_page(ros_graph, browser, "document.getElementById('uav-uav_2').dataset.state === 'FAILED'")
    assert _wait_page(ros_graph, browser, "document.getElementById('plan-id').textContent.startsWith('1 ')"), \
        "the re-plan did not reach the page"
    ros_graph.spin_for(1.0)
    assert not recorder.finished, "the mission ended before the page could be photographed"
    browser.screenshot(SCREENSHOT)
    print(f"screenshot: {SCREENSHOT}")

    browser.call("Page.reload")  # the server keeps the state: a reloaded page shows it all again
    assert _wait_page(ros_graph, browser, DROPOUT, timeout=10), "after a reload the drop-out event is gone"
    assert _wait_page(ros_graph, browser, COLLECTED, timeout=10)

    assert ros_graph.spin_until(lambda: recorder.finished, timeout=60), "the mission did not finish"
    final = recorder.progress
    shown = _wait_page(ros_graph, browser, f"{COLLECTED} === {final.collected} && "
                       f"document.getElementById('n-collected').textContent === '{final.collected}' && "
                       "document.getElementById('n-pending').textContent === '0'", timeout=10)
    assert shown, (browser.js(COLLECTED), final.collected)
    abandoned = browser.js("[...document.querySelectorAll('#sensors circle[data-state=abandoned] title')]"
                           ".map(t => t.textContent)")
    assert len(abandoned) == final.abandoned and all("abandoned: " in t for t in abandoned), abandoned
    assert browser.errors == [], browser.errors
    print(f"browser test: {time.monotonic() - t0:.1f} s")


SWAP_BUTTON = "document.querySelector('#uav-table tr[data-uav={uav}] button[data-action=confirm_swap]')"


def test_the_swap_button_shows_for_a_uav_in_turnaround_and_a_click_brings_the_answer_to_the_events(
        ros_graph, browser) -> None:
    from rclpy.node import Node

    from uav_fleet_msgs.msg import UavStatus
    from uav_fleet_planner.nodes import interfaces as itf

    web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0)]))
    probe = ros_graph.add(Node("status_probe", context=ros_graph.context))
    details = {"uav_1": (UavStatus.IDLE, ""), "uav_2": (UavStatus.LANDED, "turnaround: battery 40 % below 95 %")}
    pubs = {u: probe.create_publisher(UavStatus, itf.uav_topic(u, "status"), itf.STREAM) for u in details}

    def publish() -> None:
        for uav_id, (state, detail) in details.items():
            msg = UavStatus(uav_id=uav_id, state=state, detail=detail, battery_pct=40.0, current_waypoint=-1)
            msg.pose.position.x, msg.pose.position.y = 1000.0, 1000.0
            pubs[uav_id].publish(msg)
    probe.create_timer(0.1, publish)
    browser.open(web.url)
    shown = f"(() => {{ const b = {SWAP_BUTTON.format(uav='uav_2')}; return b && !b.hidden && b.getBoundingClientRect().toJSON(); }})()"
    box = _wait_page(ros_graph, browser, shown)
    assert box, "no swap button shown for uav_2 in turnaround"
    assert browser.js(f"{SWAP_BUTTON.format(uav='uav_1')}.hidden"), "uav_1 is not in turnaround: no button"
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    for kind in ("mousePressed", "mouseReleased"):
        browser.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
    answer = "[...document.querySelectorAll('#events li.action')].map(li => li.textContent).find(t => t.includes('uav_2'))"
    shown = _wait_page(ros_graph, browser, answer, timeout=10)
    assert shown and "no service /uav_2/uav_proxy/confirm_swap" in shown and "from 127.0.0.1" in shown, shown
    assert _wait_page(ros_graph, browser, f"{SWAP_BUTTON.format(uav='uav_2')}.dataset.answer === 'refused'")
    assert browser.errors == [], browser.errors
