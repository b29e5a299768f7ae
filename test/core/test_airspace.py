"""No-fly zones and the geofence: the scenario fields, the shortest allowed paths, and plans,
re-plans and flown routes that keep out of every zone and inside the fence.

The route check here is written independently of the planner's geometry: each leg is tested
with plain segment/polygon arithmetic against the zones and the fence as given in the scenario.
"""

from __future__ import annotations

import math
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uav_fleet_planner.core.airspace import Airspace, NoFlyCircle, NoFlyPolygon
from uav_fleet_planner.core.collection_points import collection_points
from uav_fleet_planner.core.pipeline import NO_PERMITTED_POINT, PlannerSettings, build_problem, plan_mission
from uav_fleet_planner.core.plan import TURN_POINT_CP_ID, check_plan, plan_from_json, plan_to_json
from uav_fleet_planner.core.replan import FleetState, UavState, replan
from uav_fleet_planner.core.scenario import (
    Scenario, ScenarioError, Sensor, Uav, load_scenario, save_scenario, scenario_from_dict, scenario_to_dict,
)
from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.core.vehicle import flight_routes
from uav_fleet_planner.mavlink.mission import build_mission

FIXTURES = Path(__file__).parent / "fixtures"
QUICK = PlannerSettings(SearchSettings(population=8, generations=10))


# --------------------------------------------------------------------------- independent check


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p, q, a, b) -> bool:
    """The closed segments pq and ab share a point."""
    d1, d2, d3, d4 = _cross(a, b, p), _cross(a, b, q), _cross(p, q, a), _cross(p, q, b)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 and d2 and d3 and d4:
        return True

    def on(o, a, b):
        return min(a[0], b[0]) - 1e-9 <= o[0] <= max(a[0], b[0]) + 1e-9 and \
            min(a[1], b[1]) - 1e-9 <= o[1] <= max(a[1], b[1]) + 1e-9
    return any(d == 0 and on(*t) for d, t in ((d1, (p, a, b)), (d2, (q, a, b)), (d3, (a, p, q)), (d4, (b, p, q))))


def _point_segment(p, a, b) -> float:
    ax, ay, bx, by = *a, *b
    t = ((p[0] - ax) * (bx - ax) + (p[1] - ay) * (by - ay)) / max((bx - ax) ** 2 + (by - ay) ** 2, 1e-300)
    t = min(1.0, max(0.0, t))
    return math.dist(p, (ax + t * (bx - ax), ay + t * (by - ay)))


def _segment_segment(p, q, a, b) -> float:
    if _segments_cross(p, q, a, b):
        return 0.0
    return min(_point_segment(p, a, b), _point_segment(q, a, b), _point_segment(a, p, q), _point_segment(b, p, q))


def _inside(p, ring) -> bool:
    """Even-odd rule."""
    x, y = p
    inside = False
    for (x1, y1), (x2, y2) in zip(ring, ring[1:] + ring[:1]):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def leg_violations(p, q, airspace: Airspace, margin: float) -> list[str]:
    """Why the straight leg p -> q comes within ``margin`` of a zone or of the fence's edge, or
    leaves the fence (empty: it keeps clear)."""
    out = []
    for i, z in enumerate(airspace.no_fly):
        if isinstance(z, NoFlyCircle):
            d = _point_segment((z.x, z.y), p, q) - z.radius_m
        else:
            ring = list(z.vertices)
            d = 0.0 if _inside(p, ring) else min(_segment_segment(p, q, a, b) for a, b in zip(ring, ring[1:] + ring[:1]))
        if d <= 0 or d < margin:
            out.append(f"leg {p} -> {q} passes {d:.3f} m from no_fly[{i}]")
    if airspace.geofence is not None:
        ring = list(airspace.geofence)
        if not (_inside(p, ring) and _inside(q, ring)):
            out.append(f"leg {p} -> {q} leaves the geofence")
        d = min(_segment_segment(p, q, a, b) for a, b in zip(ring, ring[1:] + ring[:1]))
        if d <= 0 or d < margin:
            out.append(f"leg {p} -> {q} passes {d:.3f} m from the geofence")
    return out


def plan_violations(scenario: Scenario, plan, margin: float) -> list[str]:
    out = []
    for u in plan.uavs:
        pts = [(u.start_x, u.start_y)] + [(s.x, s.y) for s in u.stops] + [(u.dock_x, u.dock_y)]
        for p, q in zip(pts, pts[1:]):
            out += leg_violations(p, q, scenario.airspace, margin)
    return out


def test_independent_check_sees_a_crossing():
    a = Airspace(None, (NoFlyPolygon(((40, -10), (60, -10), (60, 10), (40, 10))), NoFlyCircle(0, 50, 10)))
    assert leg_violations((0, 0), (100, 0), a, 0.0)
    assert leg_violations((-20, 50), (20, 52), a, 0.0)
    assert not leg_violations((0, 20), (100, 20), a, 5.0)
    assert leg_violations((0, 14), (100, 14), a, 5.0)  # 4 m from the square
    f = Airspace(((0, 0), (100, 0), (100, 100), (0, 100)))
    assert leg_violations((50, 50), (150, 50), f, 0.0) and leg_violations((50, 50), (98, 50), f, 5.0)
    assert not leg_violations((10, 10), (90, 90), f, 5.0)


# --------------------------------------------------------------------------- the scenario fields


def airspace_dict(tiny: dict) -> dict:
    sc = scenario_from_dict(tiny)
    lat, lon = zip(*sc.to_geodetic_many([(-10, -10), (1010, -10), (1010, 1010), (-10, 1010)]))
    return {**tiny, "airspace_margin_m": 4.0,
            "geofence": {"polygon_latlon": [[a, b] for a, b in zip(lat, lon)]},
            "no_fly": [{"polygon": [[300, 300], [400, 300], [400, 400], [300, 400]]},
                       {"circle": {"x": 700, "y": 300, "radius_m": 60}},
                       {"circle": {"lat": sc.to_geodetic(300, 700)[0], "lon": sc.to_geodetic(300, 700)[1],
                                   "radius_m": 50}}]}


@pytest.fixture
def tiny():
    return scenario_to_dict(load_scenario(FIXTURES / "tiny.yaml"))


def test_fields_lat_lon_and_round_trip(tiny, tmp_path):
    sc = scenario_from_dict(airspace_dict(tiny))
    a = sc.airspace
    assert a.margin_m == 4.0 and len(a.no_fly) == 3
    assert np.allclose(a.geofence, [(-10, -10), (1010, -10), (1010, 1010), (-10, 1010)], atol=1e-4)
    c = a.no_fly[2]
    assert isinstance(c, NoFlyCircle) and (c.x, c.y) == pytest.approx((300, 700), abs=1e-4) and c.radius_m == 50
    save_scenario(sc, tmp_path / "z.yaml")
    assert load_scenario(tmp_path / "z.yaml") == sc
    assert scenario_from_dict(tiny).airspace.empty and "no_fly" not in scenario_to_dict(scenario_from_dict(tiny))


SQUARE = [[300, 300], [400, 300], [400, 400], [300, 400]]


@pytest.mark.parametrize("change, message", [
    ({"no_fly": [{"polygon": SQUARE}, {"polygon": [[0, 0], [10, 10], [10, 0], [0, 10]]}]},
     "<dict>: no_fly[1]: polygon intersects itself"),
    ({"no_fly": [{"polygon": [[0, 0], [10, 10]]}]}, "<dict>: no_fly[0]: polygon needs at least 3 vertices, got 2"),
    ({"no_fly": [{"polygon": [[0, 0], [10, "a"], [5, 5]]}]},
     "<dict>: no_fly[0].polygon[1]: expected two finite numbers, got list"),
    ({"no_fly": [{"circle": {"x": 5, "y": 5, "radius_m": 0}}]}, "<dict>: no_fly[0].circle.radius_m: must be > 0"),
    ({"no_fly": [{"circle": {"x": 5, "y": 5, "lat": 1, "radius_m": 3}}]},
     "<dict>: no_fly[0].circle: expected x, y (m) or lat, lon (degrees)"),
    ({"no_fly": [{"square": 1}]}, "<dict>: no_fly[0].square: unknown field"),
    ({"no_fly": [{"polygon": SQUARE, "polygon_latlon": SQUARE}]}, "<dict>: no_fly[0]: expected one of polygon"),
    ({"no_fly": [{"polygon_latlon": [[95, 0], [1, 1], [1, 0]]}]},
     "<dict>: no_fly[0].polygon_latlon[0]: not a latitude, longitude"),
    ({"no_fly": {"polygon": SQUARE}}, "<dict>: no_fly: expected a list, got dict"),
    ({"no_fly": [{"circle": {"x": 500, "y": 500, "radius_m": 10}}]}, "<dict>: dock: inside no_fly[0]"),
    ({"no_fly": [{"polygon": [[90, 90], [130, 90], [130, 130], [90, 130]]}]}, "<dict>: sensors[0]: inside no_fly[0]"),
    ({"geofence": {"polygon": [[-5, -5], [900, -5], [900, 900], [-5, 900]]}},
     "<dict>: uavs[1].start: outside the geofence"),
    ({"geofence": {"polygon": [[0, 0], [10, 10], [10, 0], [0, 10]]}}, "<dict>: geofence: polygon intersects itself"),
    ({"airspace_margin_m": -1}, "<dict>: airspace_margin_m: must be >= 0 (got -1)"),
    ({"geofence": {"polygon": [[-5, -5], [1005, -5], [1005, 1005], [-5, 1005]]}, "airspace_margin_m": 600},
     "<dict>: geofence: no room inside it once the margin (600 m) is kept from its edge"),
])
def test_errors_name_the_field(tiny, change, message):
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict({**tiny, **change})
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_sensor_added_in_a_zone_by_a_replan_is_refused(tiny):
    sc = scenario_from_dict({**tiny, "no_fly": [{"polygon": SQUARE}]})
    plan = plan_mission(sc, QUICK)
    state = FleetState([UavState(u.id, u.start_x, u.start_y, u.budget_s, airborne=False) for u in sc.uavs],
                       added=[Sensor(50, 350, 350)])
    with pytest.raises(ScenarioError, match=r"fleet state: sensors\[7\]: inside no_fly\[0\]"):
        replan(sc, plan, state, QUICK)


# --------------------------------------------------------------------------- shortest paths


def test_detour_around_a_square_is_the_known_shortest_path():
    a = Airspace(None, (NoFlyPolygon(((40, -10), (60, -10), (60, 10), (40, 10))),), margin_m=2.0)
    d = a.detours(np.array([(0.0, 0.0), (100.0, 0.0), (0.0, 50.0)]))
    # corners 2 m (margin) + 0.5 m (clearance) out: (37.5, +-12.5) and (62.5, +-12.5)
    expected = 2 * math.hypot(37.5, 12.5) + 25.0
    assert d.matrix[0, 1] == pytest.approx(expected) and d.matrix[1, 0] == pytest.approx(expected)
    turns = d.via(0, 1)
    assert len(turns) == 2 and abs(turns[0][1]) == pytest.approx(12.5) and turns[0][0] == pytest.approx(37.5)
    assert d.via(1, 0) == turns[::-1]
    assert d.matrix[0, 2] == pytest.approx(50.0) and d.via(0, 2) == []  # visible: straight
    assert np.allclose(d.matrix, d.matrix.T)


def test_path_stays_inside_a_concave_fence():
    # a U-shaped fence: from one arm's tip to the other's the path goes round the bottom
    fence = ((0, 0), (100, 0), (100, 100), (70, 100), (70, 30), (30, 30), (30, 100), (0, 100))
    a = Airspace(fence, (), margin_m=3.0)
    d = a.detours(np.array([(15.0, 90.0), (85.0, 90.0)]))
    pts = [(15.0, 90.0), *d.via(0, 1), (85.0, 90.0)]
    assert len(pts) == 4
    assert sum(math.dist(p, q) for p, q in zip(pts, pts[1:])) == pytest.approx(d.matrix[0, 1])
    assert d.matrix[0, 1] > 2 * 60  # well below y = 30 and back up
    for p, q in zip(pts, pts[1:]):
        assert leg_violations(p, q, a, 3.0 - 1e-6) == []


def test_unreachable_point_has_infinite_distance():
    ring = NoFlyPolygon(((-50, -50), (50, -50), (50, 50), (-50, 50)))
    fence = ((-40, -40), (40, -40), (40, 40), (-40, 40))
    a = Airspace(((-200, -200), (200, -200), (200, 200), (-200, 200)), (ring,), margin_m=0.0)
    d = a.detours(np.array([(100.0, 100.0), (150.0, 100.0)]))
    assert d.matrix[0, 1] == pytest.approx(50)
    boxed = Airspace(fence, (NoFlyPolygon(((-10, -45), (10, -45), (10, 45), (-10, 45))),), margin_m=0.0)
    d = boxed.detours(np.array([(-30.0, 0.0), (30.0, 0.0)]))
    assert math.isinf(d.matrix[0, 1]) and d.via(0, 1) == []


def random_zones(rng: random.Random, count: int, keep_clear: list, size: float, clear_m: float) -> list:
    """Star-shaped polygons and circles at random, none within ``clear_m`` of ``keep_clear``."""
    zones = []
    while len(zones) < count:
        cx, cy, r = rng.uniform(0, size), rng.uniform(0, size), rng.uniform(0.02, 0.08) * size
        if any(math.dist((cx, cy), p) < r * 1.2 + clear_m for p in keep_clear):
            continue
        if rng.random() < 0.3:
            zones.append(NoFlyCircle(cx, cy, r))
        else:
            k = rng.randint(3, 8)
            angles = [2 * math.pi * (i + rng.uniform(0.1, 0.9)) / k for i in range(k)]  # one per sector
            zones.append(NoFlyPolygon(tuple((cx + r * rng.uniform(0.4, 1.0) * math.cos(t),
                                             cy + r * rng.uniform(0.4, 1.0) * math.sin(t)) for t in angles)))
    return zones


def random_scenario(seed: int, zones: int = 8, sensors: int = 30) -> Scenario:
    rng = random.Random(seed)
    size, margin = 1000.0, 5.0
    dock = (size / 2, size / 2)
    fence = ((-20, -20), (size + 20, -20), (size + 20, size * 0.6), (size * 0.7, size + 20), (-20, size + 20))
    starts: list = []
    while len(starts) < 3:
        p = (rng.uniform(50, 950), rng.uniform(50, 950))
        if Airspace(fence, margin_m=2 * margin).is_free(*p):
            starts.append(p)
    airspace_zones = random_zones(rng, zones, [dock, *starts], size, margin + 1)
    a = Airspace(fence, tuple(airspace_zones), margin)
    placed: list[Sensor] = []
    while len(placed) < sensors:
        x, y = rng.uniform(0, size), rng.uniform(0, size)
        if a.reasons([(x, y)])[0] is None:
            placed.append(Sensor(len(placed), x, y, buffer_bytes=2e4))
    uavs = tuple(Uav(f"uav_{k}", *p, speed_mps=10, endurance_s=900, t0_s=20) for k, p in enumerate(starts))
    return Scenario("random zones", -20, size + 20, -20, size + 20, -37.8, 145.3, 0.0, *dock, uavs, tuple(placed),
                    link_range_m=40.0, airspace=a)


@pytest.mark.parametrize("seed", range(6))
def test_random_zones_no_leg_crosses_a_zone_or_leaves_the_fence(seed):
    sc = random_scenario(seed)
    plan = plan_mission(sc, replace(QUICK, search=replace(QUICK.search, seed=seed)))
    assert check_plan(sc, plan) == []
    assert plan_violations(sc, plan, sc.airspace.margin_m - 1e-6) == []
    assert plan.visited_sensors  # something was flown
    turns = [s for u in plan.uavs for s in u.stops if s.turn_point]
    assert all(s.sensor_ids == [] and s.arrival_s == s.departure_s for s in turns)
    # the problem's matrix is the flown distance: each route's length is its detour length
    problem = build_problem(sc, collection_points(sc, seed))
    assert np.all(problem.dist >= np.hypot(*(problem.xy[:, None] - problem.xy[None]).transpose(2, 0, 1)) - 1e-9)


def test_detours_make_the_budget_and_the_flown_route_agree():
    sc = random_scenario(3, zones=12)
    plan = plan_mission(sc, QUICK)
    assert any(s.turn_point for u in plan.uavs for s in u.stops)  # at least one detour flown
    for u in plan.uavs:
        if u.stops:
            assert u.duration_s <= u.budget_s + 1e-6
    # the plan's JSON carries the turn points
    again = plan_from_json(plan_to_json(plan))
    assert [s.turn_point for u in again.uavs for s in u.stops] == [s.turn_point for u in plan.uavs for s in u.stops]


def test_check_plan_finds_a_leg_through_a_zone():
    sc = random_scenario(3, zones=12)
    plan = plan_mission(sc, QUICK)
    u = next(u for u in plan.uavs if any(s.turn_point for s in u.stops))

    def flying(stops):  # the plan with u's stops replaced (the plan classes are frozen)
        return replace(plan, uavs=[replace(x, stops=stops) if x is u else x for x in plan.uavs])

    straight = [s for s in u.stops if not s.turn_point]  # straight through the zones
    errors = check_plan(sc, flying(straight))
    assert any(e.startswith(f"{u.uav_id}: leg ") and "crosses no_fly[" in e for e in errors), errors
    fenced = replace(sc, airspace=replace(sc.airspace, no_fly=()))
    far = replace(straight[0], x=sc.x_max, y=sc.y_max)  # the fence cuts that corner off
    assert any("leaves the geofence" in e for e in check_plan(fenced, flying([far])))


def test_replan_with_zones_keeps_clear():
    sc = random_scenario(4, zones=10)
    plan = plan_mission(sc, QUICK)
    moving = next(u for u in plan.uavs if u.stops)
    first = next(s for s in moving.stops if not s.turn_point)
    state = FleetState([UavState(u.uav_id, first.x if u is moving else u.start_x,
                                 first.y if u is moving else u.start_y, 600.0) for u in plan.uavs],
                       collected=list(first.sensor_ids), time_s=first.departure_s)
    new = replan(sc, plan, state, QUICK)
    assert check_plan(sc, new) == []
    assert plan_violations(sc, new, sc.airspace.margin_m - 1e-6) == []
    assert not set(new.visited_sensors) & set(first.sensor_ids)


def test_collection_point_in_a_margin_moves_or_its_sensors_are_abandoned(tiny):
    # sensor 5 at (100, 900) is 2 m from the zone; the margin is 5 m
    zone = {"polygon": [[102, 850], [150, 850], [150, 950], [102, 950]]}
    moved = scenario_from_dict({**tiny, "no_fly": [zone], "airspace_margin_m": 5})
    plan = plan_mission(moved, QUICK)
    assert check_plan(moved, plan) == []
    stop = next((s for u in plan.uavs for s in u.stops if 5 in s.sensor_ids), None)
    if stop is not None:
        assert stop.x <= 97 + 1e-6 and math.dist((stop.x, stop.y), (100, 900)) <= moved.link_range_m
    assert 5 not in plan.abandoned or plan.abandoned[5] != NO_PERMITTED_POINT
    lost = scenario_from_dict({**tiny, "no_fly": [zone], "airspace_margin_m": 5, "link_range_m": 2})
    plan = plan_mission(lost, QUICK)
    assert plan.abandoned[5] == NO_PERMITTED_POINT and check_plan(lost, plan) == []


def test_dock_in_a_margin_leaves_by_the_nearest_free_point(tiny):
    zone = {"polygon": [[503, 400], [600, 400], [600, 600], [503, 600]]}  # 3 m east of the dock
    sc = scenario_from_dict({**tiny, "no_fly": [zone]})
    plan = plan_mission(sc, QUICK)
    assert check_plan(sc, plan) == [] and plan.visited_sensors
    assert plan_violations(sc, plan, 0.0) == []


# --------------------------------------------------------------------------- flown as waypoints


def test_turn_points_are_pass_through_waypoints_and_plain_mission_items():
    sc = random_scenario(3, zones=12)
    plan = plan_mission(sc, QUICK)
    routes = flight_routes(plan, sc)
    passes = [w for r in routes.values() for w in r.waypoints if w.pass_through]
    assert passes and all(w.hover_s == 0 and w.sensor_ids == () and w.cp_id == TURN_POINT_CP_ID for w in passes)
    lat, lon = sc.to_geodetic(passes[0].x, passes[0].y)
    assert (passes[0].lat, passes[0].lon) == pytest.approx((lat, lon))
    route = next(r for r in routes.values() if any(w.pass_through for w in r.waypoints))
    mission = build_mission(route)
    for w, seq in zip(route.waypoints, mission.waypoint_seqs):
        if w.pass_through:
            assert mission.items[seq].param1 == 0  # no hold


def test_check_routes_uses_detours():
    sc = random_scenario(5)
    cps = collection_points(sc, 0)
    p = build_problem(sc, cps)
    euclid = np.hypot(*(p.xy[:, None] - p.xy[None]).transpose(2, 0, 1))
    i, j = np.unravel_index(np.argmax(p.dist - euclid), p.dist.shape)
    assert p.dist[i, j] > euclid[i, j] + 1  # some pair detours
    assert p.route_distance(0, [int(i), int(j)]) == pytest.approx(
        p.dist_start[0, i] + p.dist[i, j] + p.dist_end[0, j])


def test_the_bench_peers_get_the_same_detour_distances():
    from uav_fleet_planner.bench.peers import TIME_TICKS, IntegerData

    sc = random_scenario(5)
    p = build_problem(sc, collection_points(sc, 0))
    data = IntegerData.from_problem(p)
    scale = TIME_TICKS / p.budget.max()
    assert np.array_equal(data.travel[0][:p.n, :p.n], np.ceil(p.dist / p.speed[0] * scale).astype(np.int64))
    start, end = data.start[0], data.end[0]
    assert data.travel[0][start, :p.n].tolist() == np.ceil(p.dist_start[0] / p.speed[0] * scale).astype(int).tolist()
    assert data.travel[0][:p.n, end].tolist() == np.ceil(p.dist_end[0] / p.speed[0] * scale).astype(int).tolist()


def test_time_limit_too_short_for_the_detours_gives_an_empty_safe_plan():
    from uav_fleet_planner.core.pipeline import AIRSPACE_SHORT_NOTE, TIME_SHORT

    sc = random_scenario(2)
    settings = PlannerSettings(SearchSettings(population=8, generations=10, time_limit=1e-6))
    for plan in (plan_mission(sc, settings),
                 replan(sc, plan_mission(sc, QUICK), FleetState([UavState(u.id, u.start_x, u.start_y, 600.0)
                                                                 for u in sc.uavs]), settings)):
        assert plan.note == AIRSPACE_SHORT_NOTE and not any(u.stops for u in plan.uavs)
        assert set(plan.abandoned.values()) <= {TIME_SHORT, NO_PERMITTED_POINT} and check_plan(sc, plan) == []
        assert len(plan.abandoned) == len(sc.sensors)
