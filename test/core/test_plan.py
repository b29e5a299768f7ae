"""Plan model: JSON round trip and check_plan on a hand-made plan of the tiny scenario."""

import copy
import math
from dataclasses import FrozenInstanceError, replace
from pathlib import Path

import pytest

from uav_fleet_planner.core.metrics import Metrics
from uav_fleet_planner.core.plan import (
    TURN_POINT_CP_ID,
    Plan,
    Stop,
    UavPlan,
    check_plan,
    plan_from_json,
    plan_to_json,
    start_time_of,
    uav_plan_from_route,
)
from uav_fleet_planner.core.replan import FleetState, UavState
from uav_fleet_planner.core.scenario import load_scenario

FIXTURES = Path(__file__).parent / "fixtures"


def _uav(sc, uav_id, stops_spec):
    """UavPlan flying ``stops_spec`` = [(x, y, sensor_ids)] with exact times."""
    u = sc.uav(uav_id)
    t, pos, stops = u.t0_s / 2, (u.start_x, u.start_y), []
    for n, (x, y, ids) in enumerate(stops_spec):
        t += math.dist(pos, (x, y)) / u.speed_mps
        hover = sc.hover.hover_time([sc.sensor(i) for i in ids])
        stops.append(Stop(n, list(ids), x, y, *sc.to_geodetic(x, y), t, t + hover))
        t, pos = t + hover, (x, y)
    return UavPlan(uav_id, stops, u.start_x, u.start_y, sc.dock_x, sc.dock_y, u.speed_mps, u.t0_s / 2,
                   u.t0_s / 2, u.budget_s)


@pytest.fixture
def sc():
    return load_scenario(FIXTURES / "tiny.yaml")


@pytest.fixture
def plan(sc):
    u1 = _uav(sc, "uav_1", [(100, 100, (1, 2)), (100, 900, (5,))])
    u2 = _uav(sc, "uav_2", [(900, 900, (3, 4))])
    return Plan(0, "tiny", "collaborative", "memetic", 0, {"population": 8}, [u1, u2],
                {6: "not enough battery in the fleet", 7: "sensor dead"})


def test_valid_plan_and_its_figures(sc, plan):
    assert check_plan(sc, plan) == []
    u1 = plan.uavs[0]
    d = math.hypot(100, 100) + 800 + math.hypot(400, 400)
    assert u1.distance_m == pytest.approx(d)
    assert u1.duration_s == pytest.approx(20 + d / 10 + 14 + 22)
    assert u1.sensor_ids == [1, 2, 5] and plan.visited_sensors == [1, 2, 5, 3, 4]
    assert plan.uav("uav_2").stops[0].arrival_s == pytest.approx(10 + math.hypot(100, 100) / 10)


def test_json_round_trip(plan):
    text = plan_to_json(plan)
    assert '"6": "not enough battery in the fleet"' in text
    back = plan_from_json(text)
    assert back == plan and back.abandoned[7] == "sensor dead"


def _errors(sc, plan, edit):
    """check_plan of ``plan`` edited in place (a copy), or of the plan ``edit`` returns."""
    p = copy.deepcopy(plan)
    edited = edit(p)
    return check_plan(sc, edited if isinstance(edited, Plan) else p)


def _edit_uav(p, k, **changes):
    """``p`` with UAV ``k``'s fields changed (the plan classes are frozen)."""
    return replace(p, uavs=[replace(u, **changes) if i == k else u for i, u in enumerate(p.uavs)])


def _edit_stop(p, k, n, **changes):
    """``p`` with stop ``n`` of UAV ``k`` changed."""
    stops = p.uavs[k].stops
    return _edit_uav(p, k, stops=[replace(s, **changes) if i == n else s for i, s in enumerate(stops)])


@pytest.mark.parametrize("edit, expected", [
    (lambda p: p.abandoned.pop(6), "sensor 6: neither visited nor abandoned"),
    (lambda p: p.abandoned.pop(7), "sensor 7: dead but not abandoned"),
    (lambda p: p.abandoned.update({3: "x"}), "sensor 3: abandoned (x) but on uav_2"),
    (lambda p: p.uavs[1].stops[0].sensor_ids.append(1), "sensor 1: on uav_2 and on uav_1"),
    (lambda p: p.uavs[1].stops[0].sensor_ids.append(7), "sensor 7: dead but visited by uav_2"),
    (lambda p: p.abandoned.update({99: "x"}), "sensor 99: not in scenario 'tiny'"),
    (lambda p: _edit_stop(p, 0, 1, arrival_s=10.0), "uav_1: stop 1 arrives at 10.000"),
    (lambda p: _edit_stop(p, 0, 0, departure_s=p.uavs[0].stops[0].arrival_s + 1),
     "uav_1: stop 0 hovers 1.000 s, needs 14.000 s"),
    (lambda p: _edit_stop(p, 0, 0, x=200.0), "uav_1: stop 0 arrives"),
    (lambda p: _edit_uav(p, 0, budget_s=100.0), "uav_1: duration"),
    (lambda p: _edit_uav(p, 0, budget_s=9000.0), "uav_1: budget 9000.000 s exceeds T_max - reserve"),
    (lambda p: _edit_uav(p, 1, alive=False), "uav_2: dead UAV has stops"),
])
def test_check_plan_finds_each_fault(sc, plan, edit, expected):
    assert any(e.startswith(expected) for e in _errors(sc, plan, edit)), _errors(sc, plan, edit)


def test_link_range_is_checked(sc, plan):
    def move(p):  # hover 60 m from sensors 3 and 4 with consistent times: only the range is wrong
        p.uavs[1] = _uav(sc, "uav_2", [(960, 960, (3, 4))])
    errs = _errors(sc, plan, move)
    assert errs == ["uav_2: stop 0: sensor 3 out of link range", "uav_2: stop 0: sensor 4 out of link range"]


def test_budget_violation_of_a_long_route(sc):
    sc = replace(sc, uavs=(replace(sc.uavs[0], speed_mps=5.0),))
    u = _uav(sc, "uav_1", [(100, 100, (1, 2)), (900, 100, (6,)), (900, 900, (3, 4)), (100, 900, (5,))])
    p = Plan(0, "tiny", "collaborative", "memetic", 0, {}, [u], {7: "sensor dead"})
    assert u.duration_s > u.budget_s
    assert check_plan(sc, p) == [f"uav_1: duration {u.duration_s:.3f} s exceeds budget 540.000 s"]


def test_a_uav_plan_rebuilt_from_its_route_figures_is_the_same(sc, plan):
    """Take-off, landing and budget come back from the route's stops, duration, distance and time
    difference (as a published route carries them); without a time difference the UAV's budget."""
    for u in plan.uavs:
        uav = sc.uav(u.uav_id)
        back = uav_plan_from_route(uav, u.stops, (u.start_x, u.start_y), (u.dock_x, u.dock_y), u.duration_s,
                                   u.distance_m, u.budget_s - u.duration_s - 7.0)
        assert back.takeoff_s == pytest.approx(u.takeoff_s) and back.budget_s == pytest.approx(u.budget_s - 7.0)
        assert replace(back, takeoff_s=u.takeoff_s, budget_s=u.budget_s) == u  # and every other field equal
        assert uav_plan_from_route(uav, u.stops, (u.start_x, u.start_y), (u.dock_x, u.dock_y), u.duration_s,
                                   u.distance_m, None).budget_s == uav.budget_s


def test_a_dead_uav_rebuilt_from_its_route_has_no_time_and_no_budget(sc):
    back = uav_plan_from_route(sc.uav("uav_1"), [], (0.0, 0.0), (sc.dock_x, sc.dock_y), 0.0, 0.0, 50.0, alive=False)
    assert (back.takeoff_s, back.landing_s, back.budget_s, back.alive) == (0.0, 0.0, 0.0, False)


def test_the_start_time_is_the_first_route_s_first_arrival_less_take_off_and_first_leg(sc, plan):
    later = [replace(u, stops=[replace(s, arrival_s=s.arrival_s + 30, departure_s=s.departure_s + 30)
                               for s in u.stops]) for u in plan.uavs]
    assert start_time_of(plan.uavs) == pytest.approx(0.0)
    assert start_time_of(later) == pytest.approx(30.0)
    assert start_time_of([replace(u, stops=[]) for u in plan.uavs]) is None


# --------------------------------------------------------------------------- construction checks

_STOP = dict(cp_id=1, sensor_ids=[1, 2], x=100.0, y=100.0, lat=-37.8, lon=145.3, arrival_s=10.0, departure_s=24.0)
_UAV = dict(uav_id="uav_1", stops=[], start_x=0.0, start_y=0.0, dock_x=500.0, dock_y=500.0, speed_mps=10.0,
            takeoff_s=10.0, landing_s=10.0, budget_s=540.0)


def _uav_plan(**changes):
    return UavPlan(**{**_UAV, **changes})


def _plan(**changes):
    return Plan(**{**dict(plan_id=0, scenario_name="tiny", mode="collaborative", algorithm="memetic", seed=0,
                          settings={}, uavs=[_uav_plan()], abandoned={}), **changes})


@pytest.mark.parametrize("build, message", [
    (lambda: Stop(**{**_STOP, "cp_id": -1}), "cp_id: must be an integer in [0, 4294967295], got int -1"),
    (lambda: Stop(**{**_STOP, "cp_id": 1.0}), "cp_id: must be an integer in [0, 4294967295], got float 1.0"),
    (lambda: Stop(**{**_STOP, "sensor_ids": [1, "2"]}),
     "sensor_ids[1]: must be an integer in [0, 4294967295], got str '2'"),
    (lambda: Stop(**{**_STOP, "sensor_ids": 3}), "sensor_ids: expected list or tuple, got int 3"),
    (lambda: Stop(**{**_STOP, "cp_id": TURN_POINT_CP_ID}), "sensor_ids: a turn point reads no sensors"),
    (lambda: Stop(**{**_STOP, "x": float("nan")}), "x: not a finite number (nan)"),
    (lambda: Stop(**{**_STOP, "lat": 91.0}), "lat: must be <= 90 (got 91)"),
    (lambda: Stop(**{**_STOP, "lon": -181.0}), "lon: must be >= -180 (got -181)"),
    (lambda: Stop(**{**_STOP, "arrival_s": float("inf")}), "arrival_s: not a finite number (inf)"),
    (lambda: Stop(**{**_STOP, "departure_s": 9.0}), "departure_s: must be >= arrival_s (10), got 9"),
    (lambda: _uav_plan(uav_id=1), "uav_id: expected str, got int 1"),
    (lambda: _uav_plan(stops=[_STOP]), "stops[0]: expected Stop, got dict"),
    (lambda: _uav_plan(dock_y=float("nan")), "dock_y: not a finite number (nan)"),
    (lambda: _uav_plan(speed_mps=0.0), "speed_mps: must be > 0 (got 0)"),
    (lambda: _uav_plan(takeoff_s=-1.0), "takeoff_s: must be >= 0 (got -1)"),
    (lambda: _uav_plan(budget_s=float("inf")), "budget_s: not a finite number (inf)"),
    (lambda: _uav_plan(alive=1), "alive: expected bool, got int 1"),
    (lambda: _plan(plan_id=-1), "plan_id: must be an integer in [0, 4294967295], got int -1"),
    (lambda: _plan(mode=None), "mode: expected str, got NoneType None"),
    (lambda: _plan(seed=True), "seed: must be an integer >= 0, got bool True"),
    (lambda: _plan(settings=[]), "settings: expected dict, got list"),
    (lambda: _plan(uavs=[_uav_plan(), _uav_plan()]), "uavs[1].id: duplicate id 'uav_1' (also uavs[0])"),
    (lambda: _plan(uavs=(_uav_plan(), "uav_2")), "uavs[1]: expected UavPlan, got str 'uav_2'"),
    (lambda: _plan(abandoned={"6": "sensor dead"}), "abandoned: must be an integer in [0, 4294967295], got str '6'"),
    (lambda: _plan(abandoned={6: None}), "abandoned[6]: expected str, got NoneType None"),
    (lambda: _plan(collected=[1, -2]), "collected[1]: must be an integer in [0, 4294967295], got int -2"),
    (lambda: _plan(history=[1]), "history[0]: expected dict, got int 1"),
    (lambda: _plan(start_time_s="0"), "start_time_s: expected a number, got str '0'"),
])
def test_plan_classes_check_their_fields_on_construction(build, message):
    """Every way of building a Stop, UavPlan or Plan is checked, naming the field."""
    with pytest.raises(ValueError) as exc:
        build()
    assert str(exc.value) == message


def test_plan_classes_are_frozen(plan):
    """A plan changes only by building another (``dataclasses.replace``), which is checked too."""
    for obj, name in ((plan, "metrics"), (plan.uavs[0], "budget_s"), (plan.uavs[0].stops[0], "arrival_s")):
        with pytest.raises(FrozenInstanceError):
            setattr(obj, name, 1.0)
    with pytest.raises(ValueError, match=r"^speed_mps: must be > 0"):
        replace(plan.uavs[0], speed_mps=-1.0)


@pytest.mark.parametrize("build, message", [
    (lambda: UavState("uav_1", 0.0, float("nan"), 100.0), "y: not a finite number (nan)"),
    (lambda: UavState("uav_1", 0.0, 0.0, -1.0), "battery_s: must be >= 0 (got -1)"),
    (lambda: UavState(None, 0.0, 0.0, 1.0), "uav_id: expected str, got NoneType None"),
    (lambda: UavState("uav_1", 0.0, 0.0, 1.0, airborne="yes"), "airborne: expected bool, got str 'yes'"),
    (lambda: FleetState([UavState("uav_1", 0, 0, 1), UavState("uav_1", 0, 0, 1)]),
     "uavs[1].id: duplicate id 'uav_1' (also uavs[0])"),
    (lambda: FleetState([("uav_1", 0, 0, 1)]), "uavs[0]: expected UavState, got tuple ('uav_1', 0, 0, 1)"),
    (lambda: FleetState([], collected=[1.5]), "collected[0]: must be an integer in [0, 4294967295], got float 1.5"),
    (lambda: FleetState([], died=[-3]), "died[0]: must be an integer in [0, 4294967295], got int -3"),
    (lambda: FleetState([], added=[{"id": 3}]), "added[0]: expected Sensor, got dict"),
    (lambda: FleetState([], time_s=-1.0), "time_s: must be >= 0 (got -1)"),
    (lambda: Metrics([], -1, 0.0, 0.0), "n_sensors: must be an integer >= 0, got int -1"),
    (lambda: Metrics([{"uav_id": "uav_1"}], 1, 0.0, 0.0), "uavs[0]: expected UavMetrics, got dict"),
    (lambda: Metrics([], 1, -1.0, 0.0), "collected_priority: must be >= 0 (got -1)"),
    (lambda: Metrics([], 1, 0.0, float("inf")), "total_priority: not a finite number (inf)"),
])
def test_state_and_metrics_classes_check_their_fields_on_construction(build, message):
    """The fleet state a re-plan starts from and a plan's metrics are checked where they are built."""
    with pytest.raises(ValueError) as exc:
        build()
    assert str(exc.value) == message


def test_metrics_take_nan_as_not_reported():
    """The paper's Table 1 gives no priorities: NaN is accepted there, and frozen like the rest."""
    m = Metrics([], 128, float("nan"), float("nan"))
    assert math.isnan(m.collected_priority_share)
    with pytest.raises(FrozenInstanceError):
        m.n_sensors = 3
