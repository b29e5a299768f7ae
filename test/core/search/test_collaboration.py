"""Algorithm 1's collaboration: spare-time UAVs take the nearest abandoned nodes."""

import numpy as np

from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.collaboration import collaborate
from uav_fleet_planner.core.problem import Problem, check_routes
from uav_fleet_planner.core.search import SearchSettings, solve


def crowded() -> Problem:
    # Group 0: eight nodes around (0, 50), far too many for UAV 0; group 1: one node. Both UAVs
    # start and end near the crowd, so UAV 1 has time to help.
    xy = [[float(x), 50.0] for x in range(-40, 41, 10)][:8] + [[0.0, -20.0]]
    return Problem(xy=xy, prize=[1] * 9, service=[5] * 9, start_xy=[[0, 0], [0, 0]],
                   end_xy=[0, 0], speed=1.0, budget=160.0)


GROUPS = [list(range(8)), [8]]


def test_collaborate_appends_nearest_abandoned_nodes_within_budget():
    problem = crowded()
    inst = ev.make_instance(problem)
    state = ev.state_from_routes(inst, [[3, 4], []])
    taken = collaborate(inst, state)
    routes = ev.routes_of(state)
    assert taken > 0 and not check_routes(problem, routes)
    assert routes[0][:2] == [3, 4] and routes[0][2] == 5  # nearest to node 4 is its neighbour 5
    assert len(routes[1]) > 0


def test_collaborate_respects_the_allowed_mask():
    problem = crowded()
    allowed = np.zeros((2, 9), dtype=np.bool_)
    allowed[0, :8] = True
    allowed[1, 8] = True
    inst = ev.make_instance(problem, allowed)
    state = ev.state_from_routes(inst, [[], []])
    collaborate(inst, state)
    assert set(ev.routes_of(state)[1]) <= {8}


def test_collaborative_mode_moves_spare_uav_onto_abandoned_nodes():
    problem = crowded()
    for algorithm in ("paper", "memetic"):
        settings = dict(algorithm=algorithm, population=10, generations=20)
        alone = solve(problem, SearchSettings(mode="non_collaborative", **settings), groups=GROUPS)
        together = solve(problem, SearchSettings(mode="collaborative", **settings), groups=GROUPS)
        assert alone.routes[1] == [8]
        assert set(together.routes[1]) & set(GROUPS[0]), algorithm
        assert problem.total_prize(together.routes) > problem.total_prize(alone.routes)
        spare_alone = problem.budget[1] - problem.route_duration(1, alone.routes[1])
        spare_together = problem.budget[1] - problem.route_duration(1, together.routes[1])
        assert spare_together < spare_alone
