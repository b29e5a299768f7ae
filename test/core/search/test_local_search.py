"""Compiled moves on tiny instances with known answers."""

import numpy as np
from numba import njit

from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search import local_search as ls
from uav_fleet_planner.core.problem import Problem, check_routes


def square(**kw) -> Problem:
    # Corners of a 10 x 10 square, start and end at the origin.
    args = dict(xy=[[10, 0], [10, 10], [0, 10]], prize=[1, 1, 1], service=[0, 0, 0],
                start_xy=[[0, 0]], end_xy=[0, 0], speed=1.0, budget=100.0)
    args.update(kw)
    return Problem(**args)


def greedy_plan(seed: int, n: int, q: int, budget: float) -> tuple[Problem, tuple, tuple]:
    """``n`` random nodes over 100 x 100, ``q`` UAVs from the origin to (100, 100), and the greedy
    insertion's plan of them."""
    rng = np.random.default_rng(seed)
    problem = Problem(xy=rng.uniform(0, 100, (n, 2)), prize=rng.integers(1, 5, n), service=np.zeros(n),
                      start_xy=[[0, 0]] * q, end_xy=[100, 100], speed=1.0, budget=budget)
    inst = ev.make_instance(problem)
    state = ev.empty_state(n, q, inst)
    ev.insert_unvisited(inst, state, np.ones(n), 1.0, np.inf)
    return problem, inst, state


def test_two_opt_uncrosses_a_route():
    problem = square()
    inst = ev.make_instance(problem)
    state = ev.state_from_routes(inst, [[1, 0, 2]])
    assert ls.two_opt(inst, state, 0)
    assert state[2][0] == problem.route_duration(0, ev.routes_of(state)[0]) == 40.0


def test_or_opt_moves_a_node_to_its_best_place():
    problem = square()
    inst = ev.make_instance(problem)
    state = ev.state_from_routes(inst, [[0, 2, 1]])
    assert ls.or_opt(inst, state, 0)
    assert problem.route_distance(0, ev.routes_of(state)[0]) == 40.0


def test_insert_takes_best_ratio_and_respects_budget():
    problem = Problem(xy=[[5, 0], [0, 30]], prize=[1, 1], service=[0, 0], start_xy=[[0, 0]],
                      end_xy=[0, 0], speed=1.0, budget=20.0)
    inst = ev.make_instance(problem)
    state = ev.empty_state(2, 1, inst)
    assert ev.insert_unvisited(inst, state, np.ones(2), 1.0, np.inf) == 1
    assert ev.routes_of(state) == [[0]]


def test_replace_swaps_for_a_higher_prize_node():
    # Budget fits one of the two nodes: the search must end on the prize-5 node.
    problem = Problem(xy=[[5, 0], [6, 0]], prize=[1, 5], service=[0, 0], start_xy=[[0, 0]],
                      end_xy=[0, 0], speed=1.0, budget=12.5)
    inst = ev.make_instance(problem)
    state = ev.state_from_routes(inst, [[0]])
    assert ls.replace_pass(inst, state, np.full(1, np.nan), np.zeros(problem.n, dtype=bool))
    assert ev.routes_of(state) == [[1]]


def test_relocate_and_swap_between_routes_reduce_time():
    # Each UAV starts next to the node the other one visits.
    problem = Problem(xy=[[0, 1], [100, 1]], prize=[1, 1], service=[0, 0],
                      start_xy=[[0, 0], [100, 0]], end_xy=[[0, 0], [100, 0]], speed=1.0, budget=500.0)
    inst = ev.make_instance(problem)
    state = ev.state_from_routes(inst, [[1], [0]])
    assert ls.swap_pass(inst, state, np.full(2, np.nan))
    assert ev.routes_of(state) == [[0], [1]]
    state = ev.state_from_routes(inst, [[1, 0], []])
    assert ls.relocate_pass(inst, state, np.full(2, np.nan))
    assert sorted(map(len, ev.routes_of(state))) == [1, 1]


def test_local_search_and_ils_are_feasible_and_seeded():
    problem, inst, state = greedy_plan(seed=0, n=40, q=3, budget=180.0)
    greedy = ev.collected(inst, state)
    ls.local_search(inst, state, np.inf)
    after = ev.collected(inst, state)
    assert not check_routes(problem, ev.routes_of(state))
    assert after[0] >= greedy[0]
    runs = []
    for _ in range(2):
        current, best = ev.copy_state(state), ev.copy_state(state)
        ls.ils(inst, current, best, np.zeros(1, dtype=np.int64), ls.ruin_weights(), True, 200, 5, 0.02,
               50, np.inf, 11)
        runs.append(ev.routes_of(best))
        assert not check_routes(problem, ev.routes_of(current))
    assert runs[0] == runs[1]
    assert not check_routes(problem, runs[0])
    assert ev.collected(inst, best)[0] > after[0]


def test_reseed_moves_a_route_to_an_abandoned_node_it_can_reach():
    # One UAV visits the two cheap nodes east; the prize-5 node north is abandoned, the far one
    # out of reach: the reseeded route starts again from the northern node alone.
    problem = Problem(xy=[[10, 0], [11, 0], [0, 10], [0, 90]], prize=[1, 1, 5, 9], service=[0] * 4,
                      start_xy=[[0, 0]], end_xy=[0, 0], speed=1.0, budget=25.0)
    inst = ev.make_instance(problem)
    state = ev.state_from_routes(inst, [[0, 1]])
    ls.ruin(inst, state, 2, ls.RESEED)
    assert ev.routes_of(state) == [[2]]
    assert list(state[3]) == [-1, -1, 0, -1] and not check_routes(problem, ev.routes_of(state))


@njit
def _seed_numba(seed):
    np.random.seed(seed)


def test_reseed_starts_where_the_abandoned_prize_is():
    # One UAV visits 20 cheap nodes around a lone abandoned node west; ten abandoned nodes sit in
    # a clump north. Drawn by the abandoned prize around it, the start is in the clump nearly
    # always (a uniform draw would pick the lone node 1 time in 11).
    west = [[-10 + 0.01 * i, 0.01 * i] for i in range(20)]
    clump = [[0.3 * i, 10.0] for i in range(10)]
    xy = west + [[-10.0, 0.05]] + clump
    problem = Problem(xy=xy, prize=[1] * 20 + [5] * 11, service=[0] * 31, start_xy=[[0, 0]],
                      end_xy=[0, 0], speed=1.0, budget=1000.0)
    inst = ev.make_instance(problem)
    lone = 0
    for seed in range(300):
        _seed_numba(seed)
        state = ev.state_from_routes(inst, [list(range(20))])
        ls.ruin(inst, state, 2, ls.RESEED)
        (route,) = ev.routes_of(state)
        assert len(route) == 1 and route[0] >= 20 and not check_routes(problem, [route])
        lone += route[0] == 20
    assert lone < 10


def test_ruin_weights_follow_the_scores_and_keep_a_floor():
    weights = ls.ruin_weights()
    for _ in range(50 * ls.SEGMENT):
        ls.credit_ruin(weights, ls.RESEED, ls.SCORE_BEST)
        ls.credit_ruin(weights, ls.NEIGHBOUR_RUIN, 0.0)
    share = weights[0] / weights[0].sum()
    assert share[ls.RESEED] > 0.8
    assert share[ls.NEIGHBOUR_RUIN] >= ls.MIN_SHARE - 1e-12
    assert share[ls.STRETCH_RUIN] >= ls.MIN_SHARE - 1e-12
    np.random.seed(0)
    drawn = [ls.choose_ruin(weights) for _ in range(1000)]
    assert drawn.count(ls.RESEED) > 700 and drawn.count(ls.NEIGHBOUR_RUIN) > 10


def test_ils_uses_and_scores_the_adaptive_choice_only_when_asked():
    problem, inst, state = greedy_plan(seed=1, n=30, q=2, budget=160.0)
    for adaptive in (False, True):
        weights = ls.ruin_weights()
        current, best = ev.copy_state(state), ev.copy_state(state)
        ls.ils(inst, current, best, np.zeros(1, dtype=np.int64), weights, adaptive, 2 * ls.SEGMENT + 1,
               5, 0.02, 50, np.inf, 3)
        assert not check_routes(problem, ev.routes_of(best))
        assert (weights[0] != 1.0).any() == adaptive  # weights move after a segment, only if adaptive


def nothing_fits(inst: tuple, state: tuple) -> bool:
    """Whether no abandoned node of positive prize fits in any route."""
    q, n = inst[6].shape
    return not any(ev.fits(inst, state, k, ev.best_insertion(inst, state, v, k)[0])
                   for v in range(n) if state[3][v] < 0 and inst[1][v] > 0 for k in range(q))


def test_search_from_a_ruined_local_optimum_makes_the_moves_of_a_full_search():
    """Skipping the moves on routes a local optimum and its ruined copy share changes nothing: a
    walk of ruin, recreate and local search gives the same plans as trying every move, every pass,
    with every ruin operator; and a full local search of the result finds no move. The recreate
    from a full plan (no abandoned node fits) inserts what the plain one does, the plans said to be
    full are, and so are the routes said to be left unchanged by 2-opt and or-opt."""
    problem, inst, base = greedy_plan(seed=3, n=60, q=4, budget=160.0)
    ls.local_search(inst, base, np.inf)
    rng = np.random.default_rng(0)
    base_full, fulls, base_polished, polishes = False, 0, np.zeros(problem.q, dtype=bool), 0
    for step in range(60):
        cand = ev.copy_state(base)
        _seed_numba(step)
        ls.ruin(inst, cand, 8, step % ls.RUIN_OPERATORS)
        bias = 0.5 + rng.random(problem.n)
        plain = ev.copy_state(cand)
        count = ev.insert_unvisited(inst, plain, bias, 1.0, np.inf)
        assert ev.recreate(inst, cand, bias, 1.0, np.inf, base, base_full) == (count, nothing_fits(inst, cand))
        assert ev.routes_of(cand) == ev.routes_of(plain)
        full, skipping = ev.copy_state(cand), ev.copy_state(cand)
        ls.local_search(inst, full, np.inf)
        polished = np.zeros(problem.q, dtype=bool)
        base_full = ls.search_from(inst, skipping, np.inf, base, True, nothing_fits(inst, cand), base_polished,
                                   polished)
        assert ev.routes_of(skipping) == ev.routes_of(full)
        assert base_full == nothing_fits(inst, skipping)
        fulls += base_full
        for k in range(problem.q):  # said to be left unchanged by 2-opt and or-opt: they are
            assert not polished[k] or not (ls.two_opt(inst, ev.copy_state(skipping), k)
                                           or ls.or_opt(inst, ev.copy_state(skipping), k))
        polishes += polished.sum()
        base_polished = polished
        again = ev.copy_state(skipping)
        assert not ls.relocate_pass(inst, again, np.full(problem.q, np.nan))
        assert not ls.swap_pass(inst, again, np.full(problem.q, np.nan))
        assert not ls.replace_pass(inst, again, np.full(problem.q, np.nan), np.zeros(problem.n, dtype=bool))
        base = skipping
    assert fulls > 30 and polishes > 60  # the recreate from a full plan, and the skips, were tried


def test_a_local_search_ends_where_no_pass_finds_a_move():
    """Whatever the passes skipped as settled, the end of a local search is a local optimum of every
    move between routes; on many greedy starts of a bench shape (prizes of many values, ties rare)."""
    from uav_fleet_planner.bench.runner import Instance
    from uav_fleet_planner.bench.shapes import far_dock

    problem = Instance.from_scenario(far_dock(0), "far_dock", "anytime", "far_dock", 0).problem
    inst = ev.make_instance(problem)
    rng = np.random.default_rng(1)
    unsettled = lambda: np.full(problem.q, np.nan)  # noqa: E731
    for _ in range(200):
        state = ev.empty_state(problem.n, problem.q, inst)
        ev.insert_unvisited(inst, state, 0.5 + rng.random(problem.n), 0.5, np.inf)
        ls.local_search(inst, state, np.inf)
        assert not ls.relocate_pass(inst, state, unsettled())
        assert not ls.swap_pass(inst, state, unsettled())
        assert not ls.replace_pass(inst, state, unsettled(), np.zeros(problem.n, dtype=bool))
