"""The operator page's map carries the geofence and the no-fly zones."""

from __future__ import annotations

import math

from uav_fleet_planner.core.airspace import NoFlyCircle
from uav_fleet_planner.web.view import FleetView

from ..core.test_airspace import random_scenario


def test_map_has_the_fence_and_every_zone() -> None:
    scenario = random_scenario(2, zones=6)
    outlines = FleetView(scenario).snapshot()["map"]["airspace"]
    assert [o["kind"] for o in outlines] == ["geofence"] + ["no_fly"] * 6
    assert len(outlines[0]["ring"]) == len(scenario.airspace.geofence)
    assert all(math.dist(p, q) < 0.1 for p, q in zip(outlines[0]["ring"], scenario.airspace.geofence))
    for o, z in zip(outlines[1:], scenario.airspace.no_fly):
        if isinstance(z, NoFlyCircle):
            assert len(o["ring"]) == 32
            assert all(math.isclose(math.dist(p, (z.x, z.y)), z.radius_m, abs_tol=0.1) for p in o["ring"])
        else:
            assert all(math.dist(p, q) < 0.1 for p, q in zip(o["ring"], z.vertices)) and len(o["ring"]) == len(z.vertices)


def test_page_draws_the_fence_and_the_zones(ros_graph, browser, tmp_path) -> None:
    """The page in a real headless chromium: one dashed fence and one filled polygon per zone."""
    from rclpy.parameter import Parameter

    from uav_fleet_planner.core.scenario import save_scenario
    from uav_fleet_planner.nodes.web_view import WebViewNode

    scenario = random_scenario(2, zones=6)
    save_scenario(scenario, tmp_path / "zones.yaml")
    web = ros_graph.add(WebViewNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=str(tmp_path / "zones.yaml")), Parameter("port", value=0)]))
    browser.open(web.url)
    drawn = "[...document.querySelectorAll('#airspace polygon')].map(p => p.getAttribute('class')).join()"
    expected = ",".join(["geofence"] + ["no_fly"] * 6)
    shown = None
    for _ in range(300):  # until the first frame is drawn (each try spins the graph 0.1 s)
        shown = browser.js(drawn)
        if shown == expected:
            break
        ros_graph.spin_for(0.1)
    assert shown == expected
    assert browser.errors == [], browser.errors
