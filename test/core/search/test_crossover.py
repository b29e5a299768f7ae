"""Route exchange (vehicle-indexed SREX) on three clumps of eight nodes with known answers."""

import numpy as np

from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.crossover import neighbouring_routes, route_exchange
from uav_fleet_planner.core.problem import Problem, check_routes

# Clumps west, east and north-east (next to east), eight nodes each; three UAVs from the origin.
CENTRES = np.array([[-100.0, 0.0], [100.0, 0.0], [100.0, 60.0]])
W, E, N = ([8 * c + i for i in range(8)] for c in range(3))


def clumps() -> Problem:
    offsets = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
    xy = np.vstack([c + 5 * offsets for c in CENTRES])
    return Problem(xy=xy, prize=np.ones(24), service=np.zeros(24), start_xy=np.zeros((3, 2)),
                   end_xy=[0, 0], speed=1.0, budget=1000.0)


def parents(inst: tuple) -> tuple[tuple, tuple]:
    return ev.state_from_routes(inst, [W, E, N]), ev.state_from_routes(inst, [E, N, W])


def test_neighbouring_routes_take_the_route_nearest_to_the_first():
    inst = ev.make_instance(clumps())
    a, b = parents(inst)
    assert neighbouring_routes(inst, b, 0, 2).tolist() == [True, True, False]  # east, then north-east
    assert neighbouring_routes(inst, b, 2, 1).tolist() == [False, False, True]


def test_route_exchange_takes_b_routes_and_drops_their_nodes_from_a():
    problem = clumps()
    inst = ev.make_instance(problem)
    a, b = parents(inst)
    child = route_exchange(inst, a, b, 0, 1)
    routes = ev.routes_of(child)
    assert routes == [E, [], N]  # vehicle 0 flies b's east clump; a's east route lost its nodes
    assert all(child[3][v] == -1 for v in W)  # a's west route was replaced: abandoned
    assert check_routes(problem, routes) == []
    assert np.allclose(child[2], [problem.route_duration(k, r) for k, r in enumerate(routes)])
    assert ev.routes_of(a) == [W, E, N]  # parents untouched


def test_route_exchange_of_two_routes_keeps_every_node_once():
    problem = clumps()
    inst = ev.make_instance(problem)
    a, b = parents(inst)
    child = route_exchange(inst, a, b, 0, 2)
    assert ev.routes_of(child) == [E, N, []]
    for k, route in enumerate(ev.routes_of(child)):
        assert all(child[3][v] == k and child[0][k, child[4][v]] == v for v in route)
