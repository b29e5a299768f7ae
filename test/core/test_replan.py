"""Re-planning from a fleet state: dead UAVs, collected, added and dead sensors."""

from pathlib import Path

import pytest

from uav_fleet_planner.core.default_scenario import load_default_scenario
from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.core.pipeline import NO_UAV, OUT_OF_REACH, PlannerSettings, plan_mission
from uav_fleet_planner.core.plan import check_plan
from uav_fleet_planner.core.replan import FleetState, UavState, replan, updated_scenario
from uav_fleet_planner.core.scenario import ScenarioError, Sensor, load_scenario

FIXTURES = Path(__file__).parent / "fixtures"
QUICK = dict(population=8, generations=15)


@pytest.fixture
def tiny():
    return load_scenario(FIXTURES / "tiny.yaml")


@pytest.fixture
def previous(tiny):
    return plan_mission(tiny, PlannerSettings(SearchSettings(**QUICK)))


def _state(battery, time_s=100.0):
    return FleetState(
        uavs=[UavState("uav_1", 100.0, 100.0, battery_s=battery), UavState("uav_2", 900.0, 900.0, 500.0, alive=False)],
        collected=[1, 2], added=[Sensor(8, 120.0, 880.0, buffer_bytes=2000.0, priority=50.0)], died=[6], time_s=time_s)


def test_survivor_takes_over(tiny, previous):
    state = _state(battery=400.0)
    plan = replan(tiny, previous, state, PlannerSettings(SearchSettings(**QUICK)))
    sc = updated_scenario(tiny, state)
    assert check_plan(sc, plan) == []
    assert plan.plan_id == previous.plan_id + 1 and plan.collected == [1, 2]
    dead = plan.uav("uav_2")
    assert not dead.alive and dead.stops == []
    assert sorted(plan.uav("uav_1").sensor_ids) == [3, 4, 5, 8]
    assert plan.abandoned == {6: "sensor dead", 7: "sensor dead"}
    u1 = plan.uav("uav_1")
    assert (u1.start_x, u1.start_y, u1.takeoff_s, u1.landing_s, u1.budget_s) == (100.0, 100.0, 0.0, 10.0, 340.0)
    assert u1.stops[0].arrival_s > state.time_s


def test_nothing_in_reach_is_abandoned_with_a_reason(tiny, previous):
    state = _state(battery=150.0)
    plan = replan(tiny, previous, state, PlannerSettings(SearchSettings(**QUICK)))
    assert check_plan(updated_scenario(tiny, state), plan) == []
    assert plan.visited_sensors == []
    assert plan.abandoned == {3: OUT_OF_REACH, 4: OUT_OF_REACH, 5: OUT_OF_REACH, 8: OUT_OF_REACH,
                              6: "sensor dead", 7: "sensor dead"}


def test_no_uav_left(tiny, previous):
    state = FleetState([UavState("uav_1", 0.0, 0.0, 100.0, alive=False)], collected=[1], time_s=50.0)
    plan = replan(tiny, previous, state, PlannerSettings(SearchSettings(**QUICK)))
    assert check_plan(tiny, plan) == []
    assert [u.alive for u in plan.uavs] == [False, False] and plan.collected == [1]
    assert plan.abandoned == {2: NO_UAV, 3: NO_UAV, 4: NO_UAV, 5: NO_UAV, 6: NO_UAV, 7: "sensor dead"}


def test_bad_fleet_state(tiny, previous):
    with pytest.raises(ScenarioError, match=r"fleet state: sensors\[\d+\]\.id: duplicate id 3"):
        updated_scenario(tiny, FleetState([], added=[Sensor(3, 1.0, 1.0)]))
    with pytest.raises(ScenarioError, match="died: unknown sensor id 99"):
        updated_scenario(tiny, FleetState([], died=[99]))
    with pytest.raises(ScenarioError, match="unknown UAV id 'uav_9'"):
        replan(tiny, previous, FleetState([UavState("uav_9", 0, 0, 100)]), PlannerSettings(SearchSettings(**QUICK)))


@pytest.fixture(scope="module")
def default_case():
    sc = load_default_scenario()
    return sc, plan_mission(sc, PlannerSettings(SearchSettings(population=8, generations=3)))


def test_default_scenario_one_uav_drops_out_survivors_take_its_sensors(default_case):
    """A re-plan bounded by generations, not wall time, so that a loaded machine gets the same plan
    (``scripts/replan_latency.py`` prints re-plan latencies)."""
    sc, previous = default_case
    t_now, states, collected = 1200.0, [], []
    for u in previous.uavs:
        done = [s for s in u.stops if s.departure_s <= t_now]
        collected += [i for s in done for i in s.sensor_ids]
        x, y = (done[-1].x, done[-1].y) if done else (u.start_x, u.start_y)
        states.append(UavState(u.uav_id, x, y, battery_s=3600.0 - t_now, alive=u.uav_id != "uav_2"))
    state = FleetState(states, collected=collected, time_s=t_now)
    plan = replan(sc, previous, state, PlannerSettings(SearchSettings(population=8, generations=5)))
    assert check_plan(updated_scenario(sc, state), plan) == []
    assert plan.uav("uav_2").stops == [] and not plan.uav("uav_2").alive
    lost = set(previous.uav("uav_2").sensor_ids) - set(collected)
    assert lost and len(lost & set(plan.visited_sensors)) > 0  # survivors take some of its sensors


def test_unchanged_state_keeps_what_the_previous_plan_collects(default_case):
    sc, previous = default_case
    state = FleetState([UavState(u.id, u.start_x, u.start_y, u.endurance_s, airborne=False) for u in sc.uavs])
    plan = replan(sc, previous, state, PlannerSettings(SearchSettings(generations=0)))  # no search: the warm start itself
    assert check_plan(sc, plan) == []
    assert plan.metrics["collected_priority"] >= previous.metrics["collected_priority"] - 1e-6
    assert [u.takeoff_s for u in plan.uavs] == [u.t0_s / 2 for u in sc.uavs]


def test_battery_to_plan_with_holds_back_the_status_age_and_margin_in_the_air_only():
    from uav_fleet_planner.core.replan import battery_to_plan_with

    assert battery_to_plan_with(1000.0, 12.0, 60.0, airborne=True) == 928.0
    assert battery_to_plan_with(1000.0, -3.0, 60.0, airborne=True) == 940.0  # clock skew: no negative age
    assert battery_to_plan_with(1000.0, 12.0, 60.0, airborne=False) == 1000.0
    assert battery_to_plan_with(50.0, 12.0, 60.0, airborne=True) == 0.0


@pytest.fixture(scope="module")
def short_fleet():
    """A network the fleet cannot read all of (so a plan leaves collection points unvisited)."""
    from uav_fleet_planner.bench.scale import large_scenario

    sc = large_scenario(300, 3, seed=1)
    return sc, plan_mission(sc, PlannerSettings(SearchSettings(population=8, generations=3, seed=1)))


def _points(plan):
    """(x, y, sensor ids) of every collection point of ``plan``, on a route or not."""
    on_routes = {(s.x, s.y, tuple(s.sensor_ids)) for u in plan.uavs for s in u.stops if s.sensor_ids}
    return on_routes | {(c["x"], c["y"], tuple(c["sensor_ids"])) for c in plan.unvisited}


def test_a_replan_keeps_the_unvisited_collection_points_and_is_the_same_for_the_same_seed(short_fleet):
    sc, previous = short_fleet
    assert previous.unvisited and previous.abandoned
    covered = [i for c in _points(previous) for i in c[2]]
    assert sorted(covered) == sorted(s.id for s in sc.sensors)  # each sensor in one point, visited or not
    assert {i for c in previous.unvisited for i in c["sensor_ids"]} == set(previous.abandoned)
    state = FleetState([UavState(u.uav_id, u.start_x, u.start_y, u.budget_s, alive=k > 0)
                        for k, u in enumerate(previous.uavs)], time_s=10.0)
    settings = PlannerSettings(SearchSettings(population=8, generations=3, seed=1))
    plan = replan(sc, previous, state, settings)
    assert check_plan(updated_scenario(sc, state), plan) == []
    assert _points(plan) == _points(previous)  # nothing clustered again: the same points, visited or not
    assert plan == replan(sc, previous, state, settings)
