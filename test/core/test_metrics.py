"""Table 1 metrics of a hand-made plan of the tiny scenario, and the table writers."""

import csv
import io
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uav_fleet_planner.core.search.cost import vehicle_costs
from uav_fleet_planner.core.metrics import (
    PAPER_TABLE1, Metrics, compute_metrics, table1, table1_csv, table1_markdown,
)
from uav_fleet_planner.core.plan import Plan, Stop, UavPlan
from uav_fleet_planner.core.problem import Problem
from uav_fleet_planner.core.scenario import load_scenario

FIXTURES = Path(__file__).parent / "fixtures"
CP_XY = [(100, 100), (900, 900), (100, 900), (900, 100)]
CP_SENSORS = [(1, 2), (3, 4), (5,), (6,)]


@pytest.fixture
def case():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    hover = [sc.hover.hover_time([sc.sensor(i) for i in ids]) for ids in CP_SENSORS]
    prize = [sum(sc.sensor(i).rho for i in ids) for ids in CP_SENSORS]
    problem = Problem(xy=CP_XY, prize=prize, service=hover, start_xy=[(0, 0), (1000, 1000)], end_xy=(500, 500),
                      speed=[10, 10], budget=[540, 540], fixed_time=[20, 20])
    routes = [[0, 2], [1]]
    uavs = []
    for k, (u, route) in enumerate(zip(sc.uavs, routes)):
        t, pos, stops = 10.0, (u.start_x, u.start_y), []
        for i in route:
            t += math.dist(pos, CP_XY[i]) / 10
            stops.append(Stop(i, list(CP_SENSORS[i]), *CP_XY[i], 0.0, 0.0, t, t + hover[i]))
            t, pos = t + hover[i], CP_XY[i]
        uavs.append(UavPlan(u.id, stops, u.start_x, u.start_y, 500, 500, 10, 10, 10, 540))
    plan = Plan(0, "tiny", "collaborative", "memetic", 0, {}, uavs, {6: "not enough battery in the fleet",
                                                                    7: "sensor dead"})
    return sc, plan, problem, routes


def test_metrics_match_the_plan_and_cost(case):
    sc, plan, problem, routes = case
    m = compute_metrics(sc, plan, problem, routes)
    for k, u in enumerate(m.uavs):
        assert u.operation_duration_s == pytest.approx(problem.route_duration(k, routes[k]))
        # T_max - T_U (eq. 13) with T_max the routing budget, endurance 600 - reserve 60
        assert u.time_difference_s == pytest.approx(540 - u.operation_duration_s)
        assert u.travelled_distance_m == pytest.approx(problem.route_distance(k, routes[k]))
        assert u.time_violation_s == 0.0
    assert [u.visited_sensors for u in m.uavs] == [3, 2] and m.visited_sensors == 5 and m.n_sensors == 6
    np.testing.assert_allclose([u.operation_cost for u in m.uavs], vehicle_costs(problem, routes, "collaborative"))
    rho = {s.id: s.rho for s in sc.sensors}
    assert m.collected_priority == pytest.approx(sum(rho[i] for i in (1, 2, 3, 4, 5)))
    assert [u.collected_priority for u in m.uavs] == pytest.approx(
        [sum(rho[i] for i in u.sensor_ids) for u in plan.uavs])
    assert sum(u.collected_priority for u in m.uavs) == pytest.approx(m.collected_priority)
    assert m.total_priority == pytest.approx(sum(rho[i] for i in (1, 2, 3, 4, 5, 6)))
    assert 0 < m.collected_priority_share < 1
    assert Metrics.from_dict(m.to_dict()) == m


def test_time_violation_counts_seconds_over_budget(case):
    sc, plan, problem, routes = case
    plan = replace(plan, uavs=[replace(plan.uavs[0], budget_s=200.0), *plan.uavs[1:]])
    m = compute_metrics(sc, plan, problem, routes)
    assert m.uavs[0].time_violation_s == pytest.approx(m.uavs[0].operation_duration_s - 200.0)
    assert m.uavs[0].time_difference_s == pytest.approx(-m.uavs[0].time_violation_s)  # one definition


def test_tables(case):
    sc, plan, problem, routes = case
    plan = replace(plan, metrics=compute_metrics(sc, plan, problem, routes).to_dict())
    text = table1(plan, PAPER_TABLE1["collaborative"], labels=["ours", "paper"])
    assert "Visited sensors" in text and "5/6" in text and "126/128" in text
    assert "+210.0" in text  # the paper's total time difference
    rows = list(csv.reader(io.StringIO(table1_csv(plan, labels=["ours"]))))
    assert rows[0] == ["index", "uav", "ours"]
    visited = [r for r in rows if r[0] == "Visited sensors"]
    assert [r[2] for r in visited] == ["3", "2", "5/6"]
    md = table1_markdown(PAPER_TABLE1["non_collaborative"], labels=["paper"]).splitlines()
    assert md[0] == "| Index | UAV | paper |" and "| Visited sensors | sum | 99/128 |" in md
    assert "| Time difference T_diff (s) | sum | +3675.0 |" in md
