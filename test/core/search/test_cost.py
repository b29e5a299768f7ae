"""Q(U_j) and Q_total on a hand-computed instance."""

import numpy as np
import pytest

from uav_fleet_planner.core.search.cost import (
    DIFF_WEIGHT, VIOLATION_WEIGHT, prize_weight, time_difference, total_cost, vehicle_costs)
from uav_fleet_planner.core.problem import Problem


@pytest.fixture
def line() -> Problem:
    # Nodes on a line; UAV 0 flies 0 -> 10 -> 20 -> 30 at 2 m/s with 5 s service per node.
    return Problem(xy=[[10, 0], [20, 0], [100, 0]], prize=[1, 2, 4], service=[5, 5, 5],
                   start_xy=[[0, 0], [0, 0]], end_xy=[30, 0], speed=[2.0, 1.0],
                   budget=[40.0, 20.0], fixed_time=[3.0, 0.0])


def test_weights(line):
    assert prize_weight(line) == pytest.approx((40 + 20 + 1) / 1)


def test_time_difference(line):
    # UAV 0: 3 + 30/2 + 10 = 28 -> +12; UAV 1: 30/1 = 30 -> -10.
    assert time_difference(line, [[0, 1], []]) == pytest.approx([12.0, -10.0])


def test_vehicle_costs_by_mode(line):
    w = prize_weight(line)
    non = vehicle_costs(line, [[0, 1], []], "non_collaborative")
    assert non == pytest.approx([15.0, 30.0 + VIOLATION_WEIGHT * w * 10])
    col = vehicle_costs(line, [[0, 1], []], "collaborative")
    assert col == pytest.approx(non + np.array([DIFF_WEIGHT * 12, 0.0]))


def test_total_cost_penalises_uncollected_priority(line):
    w = prize_weight(line)
    routes = [[0, 1], []]
    assert total_cost(line, routes, "non_collaborative") == pytest.approx(
        vehicle_costs(line, routes, "non_collaborative").sum() + 4 * w)
    # Collecting more priority is always cheaper than any saving in travel time.
    assert total_cost(line, [[0, 1], []], "collaborative") < total_cost(line, [[0], []], "collaborative")


def test_unknown_mode(line):
    with pytest.raises(ValueError):
        vehicle_costs(line, [[], []], "solo")
