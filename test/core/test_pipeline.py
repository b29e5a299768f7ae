"""The pipeline from scenario to plan, on tiny cases with known answers and on the default scenario."""

import time
from dataclasses import replace
from pathlib import Path

import pytest

from uav_fleet_planner.core.collection_points import collection_points
from uav_fleet_planner.core.default_scenario import load_default_scenario
from uav_fleet_planner.core.metrics import Metrics
from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.core.pipeline import (
    EMPTY_PLAN_NOTE, FLEET_SHORT, OUT_OF_REACH, TIME_SHORT, PlannerSettings, build_problem, plan_mission,
    sn_groups,
)
from uav_fleet_planner.core.plan import check_plan, plan_to_json
from uav_fleet_planner.core.scenario import load_scenario, scenario_from_dict, scenario_to_dict

FIXTURES = Path(__file__).parent / "fixtures"
QUICK = dict(population=8, generations=15)


@pytest.fixture
def tiny():
    return load_scenario(FIXTURES / "tiny.yaml")


def test_build_problem(tiny):
    cps = collection_points(tiny, seed=0)
    p = build_problem(tiny, cps)
    assert p.n == 4 and p.q == 2
    assert p.prize.tolist() == [cp.priority for cp in cps] and p.service.tolist() == [14, 14, 22, 2]
    assert p.budget.tolist() == [540, 540] and p.fixed_time.tolist() == [20, 20]
    assert p.end_xy.tolist() == [[500, 500], [500, 500]] and p.start_xy.tolist() == [[0, 0], [1000, 1000]]


@pytest.mark.parametrize("mode", ["collaborative", "non_collaborative"])
@pytest.mark.parametrize("algorithm", ["memetic", "paper"])
def test_tiny_everything_fits(tiny, mode, algorithm):
    plan = plan_mission(tiny, PlannerSettings(SearchSettings(algorithm=algorithm, mode=mode, **QUICK)))
    assert check_plan(tiny, plan) == []
    assert sorted(plan.visited_sensors) == [1, 2, 3, 4, 5, 6]
    assert plan.abandoned == {7: "sensor dead"}
    m = Metrics.from_dict(plan.metrics)
    assert m.visited_sensors == 6 and m.n_sensors == 6 and m.collected_priority_share == pytest.approx(1.0)
    assert len(plan.history) >= 1 and (plan.mode, plan.algorithm) == (mode, algorithm)
    assert plan.uavs[0].stops[0].lat == pytest.approx(tiny.to_geodetic(plan.uavs[0].stops[0].x,
                                                                         plan.uavs[0].stops[0].y)[0])


def test_non_collaborative_stays_in_groups(tiny):
    cps = collection_points(tiny, seed=0)
    groups = sn_groups(build_problem(tiny, cps), cps, seed=0)
    assert sorted(i for g in groups for i in g) == [0, 1, 2, 3]
    assert 0 in groups[0] and 1 in groups[1]  # the pairs go to the UAV starting next to them
    plan = plan_mission(tiny, PlannerSettings(SearchSettings(mode="non_collaborative", **QUICK)))
    for k, u in enumerate(plan.uavs):
        assert {s.cp_id for s in u.stops} <= set(groups[k])
    assert sorted(i for ids in plan.groups.values() for i in ids) == [1, 2, 3, 4, 5, 6]
    assert {1, 2} <= set(plan.groups["uav_1"]) and {3, 4} <= set(plan.groups["uav_2"])


def test_sensors_out_of_every_reach(tiny):
    slow = replace(tiny, uavs=tuple(replace(u, speed_mps=2.0) for u in tiny.uavs))
    plan = plan_mission(slow, PlannerSettings(SearchSettings(**QUICK)))
    assert check_plan(slow, plan) == []
    assert plan.uav("uav_1").sensor_ids == [1, 2] and plan.uav("uav_2").sensor_ids in ([3, 4], [4, 3])
    assert plan.abandoned == {5: OUT_OF_REACH, 6: OUT_OF_REACH, 7: "sensor dead"}


def test_not_enough_battery_drops_the_lower_priority(tiny):
    d = scenario_to_dict(tiny)
    d["uavs"] = [{"id": "solo", "start": {"x": 0, "y": 0}, "speed_mps": 10, "endurance_s": 300, "t0_s": 0}]
    d["dock"] = {"x": 0, "y": 0}
    d["hover"] = {"link_rate_Bps": 1000, "hello_s": 150}
    d["sensors"] = [{"id": 1, "x": 100, "y": 0, "buffer_fill": 0, "priority": 90},
                    {"id": 2, "x": 0, "y": 100, "buffer_fill": 0, "priority": 10}]
    sc = scenario_from_dict(d)
    plan = plan_mission(sc, PlannerSettings(SearchSettings(**QUICK)))
    assert plan.visited_sensors == [1] and plan.abandoned == {2: FLEET_SHORT}
    assert plan.uavs[0].duration_s == pytest.approx(20 + 150)


def test_same_seed_same_plan(tiny):
    a = plan_mission(tiny, PlannerSettings(SearchSettings(seed=5, **QUICK)))
    b = plan_mission(tiny, PlannerSettings(SearchSettings(seed=5, **QUICK)))
    assert plan_to_json(a) == plan_to_json(b)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="mode"):
        PlannerSettings(SearchSettings(mode="solo"))
    with pytest.raises(ValueError, match="algorithm"):
        PlannerSettings(SearchSettings(algorithm="greedy"))


def test_default_scenario_collaboration_covers_more():
    sc = load_default_scenario()
    plans = {m: plan_mission(sc, PlannerSettings(SearchSettings(mode=m, population=8, generations=3, seed=1))) for m in
             ("non_collaborative", "collaborative")}
    for plan in plans.values():
        assert check_plan(sc, plan) == []
    non, col = (Metrics.from_dict(plans[m].metrics) for m in ("non_collaborative", "collaborative"))
    assert col.visited_sensors >= 120 and non.visited_sensors <= 110  # paper: 126 and 99 of 128
    assert col.total("time_difference_s") < 0.25 * non.total("time_difference_s")  # paper: 210 vs 3675 s


def test_a_limit_too_short_for_any_plan_gives_empty_routes_and_says_so():
    """100 us cannot even build the collection points of 128 sensors: the plan's routes are empty
    (trivially feasible), its note says so, and every sensor is abandoned with a reason."""
    scenario = load_default_scenario()
    plan = plan_mission(scenario, PlannerSettings(SearchSettings(time_limit=1e-4, generations=None)))
    assert plan.note.startswith(EMPTY_PLAN_NOTE) and all(not u.stops for u in plan.uavs)
    assert check_plan(scenario, plan) == []
    alive = {s.id for s in scenario.sensors if s.alive}
    assert set(plan.abandoned) == {s.id for s in scenario.sensors}
    assert {plan.abandoned[i] for i in alive} <= {TIME_SHORT, OUT_OF_REACH} and TIME_SHORT in plan.abandoned.values()
    enough = plan_mission(scenario, PlannerSettings(SearchSettings(time_limit=30.0, generations=2)))
    assert not enough.note.startswith(EMPTY_PLAN_NOTE) and enough.note.startswith("of the 30.00 s limit: ")
    assert TIME_SHORT not in enough.abandoned.values() and enough.visited_sensors


def test_a_time_limited_plan_says_how_much_of_the_limit_each_stage_used():
    """The note names every stage of the pipeline and of the search with its seconds, which add up
    to no more than the call took; without a time limit there is no such note."""
    scenario = load_default_scenario()
    t0 = time.perf_counter()
    plan = plan_mission(scenario, PlannerSettings(SearchSettings(time_limit=5.0, generations=3)))
    took = time.perf_counter() - t0
    assert plan.note.startswith("of the 5.00 s limit: ")
    parts = [part.rsplit(" ", 2) for part in plan.note.split(": ", 1)[1].split(", ")]
    assert all(unit == "s" for _, _, unit in parts)
    used = {name: float(seconds) for name, seconds, _ in parts}
    assert list(used)[:3] == ["collection points", "problem", "SN-groups"]
    assert {"distance matrix", "construction", "population", "first local search", "trials", "elite walks",
            "route pool"} <= set(used)
    assert sum(used.values()) <= took
    assert plan_mission(scenario, PlannerSettings(SearchSettings(generations=1))).note == ""


@pytest.mark.parametrize("n, limit, share, reserve", [
    (50, 0.5, 1.0, 0.07),  # at full speed: 20 ms + 1 ms per collection point
    (3000, 0.5, 1.0, 0.1),  # ... at most a fifth of the limit
    (50, 0.5, 0.5, 0.14),  # half a core: the work after the search takes twice as long
    (3000, 0.5, 0.25, 0.25),  # ... at most half the limit
    (3000, 0.5, 0.0, 0.25),  # no CPU at all so far: still at most half the limit
])
def test_the_reserve_for_building_the_plan_grows_as_the_share_of_a_core_falls(n, limit, share, reserve) -> None:
    from uav_fleet_planner.core.pipeline import plan_reserve
    from uav_fleet_planner.core.problem import Problem

    problem = Problem(xy=[[float(i), 0.0] for i in range(n)], prize=[1.0] * n, service=[0.0] * n,
                      start_xy=[[0.0, 0.0]], end_xy=[0.0, 0.0], speed=1.0, budget=10.0)
    assert plan_reserve(problem, limit, share) == pytest.approx(reserve)


def test_the_share_of_a_core_is_this_threads_cpu_over_the_wall_time_since_the_start() -> None:
    from uav_fleet_planner.core.pipeline import cpu_share

    now, cpu = time.perf_counter(), time.thread_time()
    assert cpu_share(now - 100.0, cpu) < 0.01  # no CPU over 100 s: a starved thread
    assert cpu_share(now - 1.0, cpu - 5.0) == 1.0  # more CPU than wall time: one core at most
    assert cpu_share(now - 1.0, None) == 1.0  # not known: full speed
