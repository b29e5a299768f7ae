"""check_routes: the one feasibility check."""

from uav_fleet_planner.core.problem import Problem, check_routes


def far_apart() -> Problem:
    """One vehicle whose end is 10 away from its start with a budget of 5: it cannot fly at all."""
    return Problem(xy=[[1, 0]], prize=[1], service=[0], start_xy=[[0, 0]], end_xy=[10, 0], speed=1.0,
                   budget=5.0, name="far")


def test_empty_route_is_feasible_even_out_of_reach():
    """Not sending a vehicle is always feasible: the empty plan is the trivially feasible one."""
    assert check_routes(far_apart(), [[]]) == []


def test_non_empty_route_over_budget_is_named():
    """A route that is flown must fit its budget; the error names the route and both figures."""
    assert check_routes(far_apart(), [[0]]) == ["route 0: duration 10.000000 exceeds budget 5.000000"]
