"""OR-Tools and PyVRP adapters: known optima on tiny instances, all checked by check_routes."""

from itertools import permutations

import numpy as np
import pytest

from uav_fleet_planner.bench.peers import IntegerData, solve_ortools, solve_pyvrp
from uav_fleet_planner.core.problem import Problem, check_routes

pytest.importorskip("ortools")
pytest.importorskip("pyvrp")

PEERS = [solve_ortools, solve_pyvrp]


def tiny(budget: tuple[float, float] = (11.0, 9.0)) -> Problem:
    """Two vehicles from different starts to a shared dock, with service, fixed time and speeds."""
    return Problem(
        xy=[[2, 0], [4, 0], [4, 3], [0, 4], [-3, 3], [1, 1], [6, 6]],
        prize=[3, 5, 4, 6, 2.5, 1, 9],
        service=[0.5, 0.2, 0.0, 1.0, 0.3, 0.1, 0.0],
        start_xy=[[0, 0], [0, 2]],
        end_xy=[0, 1],
        speed=[1.0, 2.0],
        budget=list(budget),
        fixed_time=[0.5, 1.0],
        name="tiny",
    )


def optimum(p: Problem) -> float:
    """Best total prize by brute force: every feasible node set per vehicle, then disjoint pairs."""
    best: list[dict[frozenset[int], float]] = []
    for k in range(p.q):
        sets: dict[frozenset[int], float] = {frozenset(): 0.0}
        for size in range(1, p.n + 1):
            grew = False
            for perm in permutations(range(p.n), size):
                s = frozenset(perm)
                if s not in sets and frozenset(perm[:-1]) in sets:
                    if p.route_duration(k, perm) <= p.budget[k]:
                        sets[s] = p.route_prize(perm)
                        grew = True
            if not grew:
                break
        best.append(sets)
    return max(a + b for sa, a in best[0].items() for sb, b in best[1].items() if not sa & sb)


@pytest.mark.parametrize("budget", [(9.0, 10.0), (10.0, 7.0), (11.0, 9.0), (12.0, 10.0)])
@pytest.mark.parametrize("solver", PEERS, ids=lambda f: f.__name__)
def test_peer_finds_the_optimum_of_a_tiny_instance(solver, budget):
    p = tiny(budget)
    opt = optimum(p)
    routes = solver(p, 1.0, 0)
    assert check_routes(p, routes) == []
    assert p.total_prize(routes) == pytest.approx(opt)
    assert 0 < opt < p.prize.sum()  # the budget binds: not every node fits


@pytest.mark.parametrize("solver", PEERS, ids=lambda f: f.__name__)
def test_peer_keeps_a_node_that_fits_exactly_only_when_rounding_allows(solver):
    # Node 0 fits with 1e-3 to spare; node 1 would exceed the budget by 1e-9.
    p = Problem(xy=[[1, 0], [0, 1]], prize=[1, 2], service=[0, 0], start_xy=[[0, 0]],
                end_xy=[0, 0], speed=1.0, budget=[2 + 1e-3])
    q = Problem(xy=[[1, 0], [0, 1]], prize=[1, 2], service=[0, 1e-9 + 1e-3], start_xy=[[0, 0]],
                end_xy=[0, 0], speed=1.0, budget=[2 + 1e-3])
    assert p.total_prize(solver(p, 0.5, 0)) == 2
    routes = solver(q, 0.5, 0)
    assert check_routes(q, routes) == [] and p.total_prize(routes) == 1


def test_integer_data_rounds_durations_up_and_the_budget_down():
    p = tiny()
    data = IntegerData.from_problem(p)
    n = p.n
    assert data.start == [n, n + 1] and data.end == [n + 2, n + 2]
    scale = 10**6 / p.budget.max()
    seconds = p.dist / p.speed[1]
    assert np.all(data.travel[1, :n, :n] >= seconds * scale)
    assert np.all(data.travel[1, :n, :n] < seconds * scale + 1)
    assert np.all(data.service >= p.service * scale)
    assert np.all(data.capacity <= (p.budget - p.fixed_time) * scale)
    # Prizes keep their ratios, and no set of routes costs as much as the smallest prize.
    assert np.allclose(data.prize / data.prize[0], p.prize / p.prize[0], rtol=1e-3)
    assert data.cost.max() * (n + p.q) < data.prize[p.prize > 0].min()
