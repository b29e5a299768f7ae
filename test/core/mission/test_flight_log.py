"""Table 1 as flown from synthetic status samples with hand-computed figures."""

from __future__ import annotations

import math

import pytest

from uav_fleet_planner.core.vehicle import VehicleState as S, VehicleStatus
from uav_fleet_planner.core.mission.flight_log import FlightLog, flight_window, flown_metrics, flown_table1
from uav_fleet_planner.core.metrics import table1
from uav_fleet_planner.core.scenario import scenario_from_dict


@pytest.fixture
def scenario():
    return scenario_from_dict({
        "name": "log",
        "bounds": {"x_min": 0, "x_max": 1000, "y_min": 0, "y_max": 1000},
        "origin": {"lat": -37.8, "lon": 145.3},
        "dock": {"x": 0, "y": 0},
        "uavs": [
            {"id": "uav_1", "start": {"x": 0, "y": 0}, "endurance_s": 600, "reserve_s": 60},
            {"id": "uav_2", "start": {"x": 0, "y": 0}, "endurance_s": 100, "reserve_s": 20},
            {"id": "uav_3", "start": {"x": 0, "y": 0}},
        ],
        "sensors": [
            {"id": 1, "x": 30, "y": 40, "priority": 10},
            {"id": 2, "x": 30, "y": 40, "priority": 20},
            {"id": 3, "x": 60, "y": 80, "priority": 30},
            {"id": 4, "x": 60, "y": 80, "priority": 40},
            {"id": 5, "x": 60, "y": 80, "priority": 99, "alive": False},
        ],
    })


def flown(log: FlightLog) -> None:
    # uav_1: take-off at 10, 50 m out, 50 m back, lands at 50 -> T_U 40 s, 100 m, sensors 1, 2.
    for t, state, x, y, bat, got in [
        (0, S.IDLE, 0, 0, 600, ()),
        (10, S.TAKING_OFF, 0, 0, 600, ()),
        (20, S.EN_ROUTE, 30, 40, 590, ()),
        (30, S.COLLECTING, 30, 40, 580, (1,)),
        (40, S.RETURNING, 0, 0, 570, (1, 2)),
        (50, S.LANDED, 0, 0, 560, (1, 2)),
        (60, S.LANDED, 0, 0, 560, (1, 2)),
    ]:
        log.record("uav_1", t, state, x, y, bat, got)
    # uav_2 (recorded out of order, states as integers): 5 -> 95 then FAILED, never lands;
    # T_U 90 s > T_max - reserve = 80 s -> 10 s violation; 100 m out (fleet: 200 m).
    log.record("uav_2", 95, int(S.FAILED), 60, 80, 0, [3])
    log.record("uav_2", 5, int(S.TAKING_OFF), 0, 0, 100, [])
    log.record("uav_2", 50, int(S.COLLECTING), 60, 80, 40, [3])
    log.record("uav_2", 99, int(S.FAILED), 60, 80, 0, [3])
    # uav_3 never takes off.
    log.record("uav_3", 0, S.IDLE, 0, 0, 3600, [])


def test_flown_metrics_by_hand(scenario):
    log = FlightLog()
    flown(log)
    m = flown_metrics(log, scenario)
    u1, u2, u3 = m.uavs
    assert [u.uav_id for u in m.uavs] == ["uav_1", "uav_2", "uav_3"]
    assert u1.operation_duration_s == pytest.approx(40.0)
    # the plan's cost function on the flown track: 100 m at 10 m/s, + DIFF_WEIGHT 0.5 x T_diff 500 s
    assert u1.operation_cost == pytest.approx(10.0 + 0.5 * 500.0)
    assert u1.time_difference_s == pytest.approx(500.0)  # routing budget 600 - 60 reserve, less T_U 40
    assert u1.collected_priority == pytest.approx(30.0)
    assert u1.visited_sensors == 2
    assert u1.travelled_distance_m == pytest.approx(100.0)
    assert u1.time_violation_s == 0.0
    assert u2.operation_duration_s == pytest.approx(90.0)
    assert u2.time_difference_s == pytest.approx(-10.0)  # 100 - 20 - 90: the violation, negated
    assert u2.time_violation_s == pytest.approx(10.0)
    weight = (540 + 80 + 3600 + 1) / 10  # fleet budget over the smallest priority
    assert u2.operation_cost == pytest.approx(10.0 + 10 * weight * 10.0)  # VIOLATION_WEIGHT x 10 s over
    assert u2.travelled_distance_m == pytest.approx(100.0)
    assert u2.visited_sensors == 1
    assert (u3.operation_duration_s, u3.visited_sensors, u3.travelled_distance_m) == (0.0, 0, 0.0)
    assert m.n_sensors == 4  # sensor 5 is dead
    assert m.collected_priority == pytest.approx(60.0)
    assert m.total_priority == pytest.approx(100.0)
    assert m.collected_priority_share == pytest.approx(0.6)
    assert m.total("travelled_distance_m") == pytest.approx(200.0)


def test_the_flown_cost_is_the_planned_cost_function_in_the_plans_mode(scenario):
    log = FlightLog()
    flown(log)
    non = flown_metrics(log, scenario, "non_collaborative").uavs[0]
    assert non.operation_cost == pytest.approx(10.0)  # no penalty on unused time: the travel time alone
    assert non.operation_cost != non.operation_duration_s
    with pytest.raises(ValueError):
        flown_metrics(log, scenario, "solo")


def test_flight_window():
    log = FlightLog()
    assert flight_window(log.track("uav_1")) is None
    log.record("uav_1", 1, S.IDLE, 0, 0, 10)
    assert flight_window(log.track("uav_1")) is None
    log.record("uav_1", 3, S.EN_ROUTE, 0, 0, 8)
    log.record("uav_1", 7, S.EN_ROUTE, 0, 0, 4)
    assert flight_window(log.track("uav_1")) == (3.0, 7.0)  # still flying: up to the last sample
    log.record("uav_1", 8, S.LOST, 0, 0, 3)
    log.record("uav_1", 9, S.EN_ROUTE, 0, 0, 2)
    assert flight_window(log.track("uav_1")) == (3.0, 8.0)


def test_record_status_and_table(scenario):
    log = FlightLog()
    flown(log)
    log.record_status(70, VehicleStatus("uav_3", S.IDLE, 0, 0, 0, math.nan, math.nan, 3600, 100, -1))
    text = flown_table1(log, scenario)
    assert "Operation duration T_U (s)" in text and "flown" in text
    assert "40.0" in text and "+500.0" in text and "3/4" in text
    both = table1(flown_metrics(log, scenario), flown_metrics(log, scenario), labels=["a", "b"])
    assert "Travelled distance (m)" in both


def test_rejects_bad_input(scenario):
    log = FlightLog()
    with pytest.raises(ValueError, match="non-finite"):
        log.record("uav_1", 0, S.IDLE, math.nan, 0, 1)
    with pytest.raises(ValueError):
        log.record("uav_1", 0, 42, 0, 0, 1)
    log.record("ghost", 0, S.IDLE, 0, 0, 1)
    with pytest.raises(ValueError, match="ghost.*known: uav_1, uav_2, uav_3"):
        flown_metrics(log, scenario)
