"""No-fly zones in the messages: a plan's turn points survive its FleetPlan message and are no
collection points; the geofence and the zones are RViz markers (no ROS graph needed)."""

from __future__ import annotations

import math

import pytest

from builtin_interfaces.msg import Time
from uav_fleet_planner.core.airspace import NoFlyCircle
from uav_fleet_planner.core.plan import TURN_POINT_CP_ID, check_plan
from uav_fleet_planner.core.pipeline import plan_mission
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.plan_io import plan_collection_points, plan_from_msg

from ..core.test_airspace import QUICK, random_scenario


def test_turn_points_survive_the_plan_message_and_are_no_collection_points() -> None:
    scenario = random_scenario(3, zones=12)
    plan = plan_mission(scenario, QUICK)
    assert any(s.turn_point for u in plan.uavs for s in u.stops)
    msg = itf.fleet_plan_msg(scenario, plan, Time(sec=5))
    turns = [w for r in msg.routes for w in r.waypoints if w.cp_id == TURN_POINT_CP_ID]
    assert turns and all(not w.sensor_ids and w.departure_s == w.arrival_s for w in turns)
    back = plan_from_msg(msg, scenario)
    assert [u.stops for u in back.uavs] == [u.stops for u in plan.uavs] and check_plan(scenario, back) == []
    cps = plan_collection_points(list(scenario.sensors), plan)
    assert TURN_POINT_CP_ID not in {c.id for c in cps} and all(c.sensor_ids for c in cps)


def test_geofence_and_zones_are_markers() -> None:
    scenario = random_scenario(1, zones=5)
    plan = plan_mission(scenario, QUICK)
    markers = itf.markers_msg(scenario, plan, itf.route_msgs(scenario, plan, Time()), Time()).markers
    fence = [m for m in markers if m.ns == "geofence"]
    zones = [m for m in markers if m.ns == "no_fly"]
    assert len(fence) == 1 and [m.id for m in zones] == list(range(5))
    ring = fence[0].points
    assert [(p.x, p.y) for p in ring[:-1]] == list(scenario.airspace.geofence)
    assert (ring[0].x, ring[0].y) == (ring[-1].x, ring[-1].y)  # closed
    for m, z in zip(zones, scenario.airspace.no_fly):
        pts = [(p.x, p.y) for p in m.points]
        assert m.type == m.LINE_STRIP and pts[0] == pts[-1]
        if isinstance(z, NoFlyCircle):
            assert all(math.dist(p, (z.x, z.y)) == pytest.approx(z.radius_m) for p in pts)
        else:
            assert pts[:-1] == list(z.vertices)
