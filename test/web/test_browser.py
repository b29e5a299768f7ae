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
