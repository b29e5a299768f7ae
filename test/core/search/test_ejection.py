"""Ejection chains across routes: an abandoned node in, a node of its route on to another."""

import numpy as np

from uav_fleet_planner.core.problem import Problem, check_routes
from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.ejection import DEPTH, best_chain, ejection_chains
from uav_fleet_planner.core.search.local_search import local_search


def local_optimum(seed: int, n: int = 30, budget: float = 200.0) -> tuple[Problem, tuple, tuple]:
    """``n`` random nodes in a 100 x 100 square, two UAVs from the origin to (100, 100), and a
    greedy plan improved by the local search until no move of it gains."""
    rng = np.random.default_rng(seed)
    problem = Problem(xy=rng.uniform(0, 100, (n, 2)), prize=rng.integers(1, 5, n), service=np.zeros(n),
                      start_xy=[[0, 0]] * 2, end_xy=[100, 100], speed=1.0, budget=budget)
    inst = ev.make_instance(problem)
    state = ev.empty_state(problem.n, problem.q, inst)
    ev.insert_unvisited(inst, state, np.ones(problem.n), 1.0, np.inf)
    local_search(inst, state, np.inf)
    return problem, inst, state


def test_a_chain_takes_in_prize_where_no_local_search_move_gains():
    problem, inst, state = local_optimum(seed=14)
    settled = ev.routes_of(state)
    local_search(inst, state, np.inf)
    assert ev.routes_of(state) == settled  # a local optimum
    before = ev.collected(inst, state)[0]
    gain, dt, length, routes, took, ejected = best_chain(inst, state, np.inf)
    assert gain > 0 and 2 <= length <= DEPTH
    u = took[0]
    assert state[3][u] < 0  # the chain starts from an abandoned node ...
    assert ejected[0] >= 0 and took[1] == ejected[0] and state[3][ejected[0]] == routes[0]  # ... ejecting one
    assert len(set(routes[:length].tolist())) == length  # every route of the chain is another one
    assert ejection_chains(inst, state, np.inf) >= 1
    after = ev.collected(inst, state)[0]
    assert after >= before + gain
    routes_after = ev.routes_of(state)
    assert check_routes(problem, routes_after) == []
    visits = [v for r in routes_after for v in r]
    assert len(visits) == len(set(visits))
    assert state[3][u] >= 0


def test_the_applied_chain_changes_prize_and_time_as_priced():
    problem, inst, state = local_optimum(seed=14)
    prize, time = ev.collected(inst, state)
    gain, dt, length, *_ = best_chain(inst, state, np.inf)
    chained = ev.copy_state(state)
    assert ejection_chains(inst, chained, np.inf) >= 1
    once = ev.copy_state(state)  # the priced chain applied by hand; ejection_chains may add more
    _, _, _, r, took, ejected = best_chain(inst, once, np.inf)
    for d in range(length):
        if ejected[d] >= 0:
            ev.remove_at(inst, once, r[d], once[4][ejected[d]])
        c, p = ev.best_insertion(inst, once, took[d], r[d])
        ev.insert_at(inst, once, took[d], r[d], p)
    p1, t1 = ev.collected(inst, once)
    assert abs(p1 - prize - gain) < 1e-9 and abs(t1 - time - dt) < 1e-6
    assert ev.collected(inst, chained)[0] >= p1


def test_no_chain_on_a_plan_that_collects_everything():
    problem, inst, state = local_optimum(seed=0, n=12, budget=1000.0)
    assert (state[3] >= 0).all()
    assert best_chain(inst, state, np.inf)[2] == 0 and ejection_chains(inst, state, np.inf) == 0
