"""Stopping criteria stop when they should, and combine."""

import pytest

from uav_fleet_planner.core.stop import FirstOf, MaxIterations, MaxRuntime, NoImprovement


def test_max_iterations_stops_after_n_calls():
    stop = MaxIterations(3)
    assert [stop(1.0) for _ in range(5)] == [False, False, False, True, True]


def test_max_runtime_stops_once_its_clock_passed_the_limit():
    now = [100.0]
    stop = MaxRuntime(0.05, clock=lambda: now[0])
    assert not stop(1.0)  # the first call starts the clock
    now[0] = 100.05
    assert not stop(1.0)  # exactly at the limit: not yet
    now[0] = 100.06
    assert stop(1.0) and stop(2.0)


def test_no_improvement_counts_calls_without_a_lower_cost():
    stop = NoImprovement(2)
    assert [stop(c) for c in [5.0, 4.0, 4.0, 3.0, 3.0, 3.5]] == [False, False, False, False, False, True]


def test_first_of_and_or_combine():
    assert FirstOf(MaxIterations(10), MaxIterations(1))(0.0) is False
    combined = MaxIterations(10) | NoImprovement(1)
    assert [combined(c) for c in [2.0, 2.0]] == [False, True]


@pytest.mark.parametrize("cls", [MaxIterations, MaxRuntime, NoImprovement])
def test_negative_limits_rejected(cls):
    with pytest.raises(ValueError):
        cls(-1)
