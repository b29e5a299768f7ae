"""The restart walk: independent short runs from fresh random plans inside one search."""

import numpy as np

from uav_fleet_planner.core.problem import Problem, check_routes
from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.local_search import ils, ruin_weights
from uav_fleet_planner.core.search.restart import RESTART_GENERATIONS, RestartWalk


def scatter(seed: int = 0) -> tuple[Problem, tuple]:
    """40 random nodes, two UAVs from the origin to (100, 100) that reach about half of them."""
    rng = np.random.default_rng(seed)
    problem = Problem(xy=rng.uniform(0, 100, (40, 2)), prize=rng.integers(1, 5, 40), service=np.zeros(40),
                      start_xy=[[0, 0]] * 2, end_xy=[100, 100], speed=1.0, budget=220.0)
    return problem, ev.make_instance(problem)


def run(inst: tuple, generations: int, seed: int) -> tuple[list, list]:
    """The walk over ``generations`` generations: each finished run's best routes, and the
    walk's best routes of every generation."""
    weights = ruin_weights()
    rng = np.random.default_rng(seed)

    def walk(current, best, stale):
        ils(inst, current, best, stale, weights, False, 20, 8, 0.02, 2000, np.inf, int(rng.integers(2**31)))

    restarted, finished, bests = RestartWalk(inst), [], []
    for t in range(1, generations + 1):
        done = restarted.step(t, walk, rng, np.inf)
        if done is not None:
            finished.append(ev.routes_of(done))
        bests.append(ev.routes_of(restarted.best))
    return finished, bests


def test_a_run_ends_every_period_with_a_feasible_plan_and_a_new_one_starts():
    problem, inst = scatter()
    finished, bests = run(inst, 2 * RESTART_GENERATIONS + 1, seed=1)
    assert len(finished) == 2  # at generations 1 + period and 1 + 2 periods
    assert finished == [bests[RESTART_GENERATIONS - 1], bests[2 * RESTART_GENERATIONS - 1]]
    assert all(check_routes(problem, routes) == [] for routes in finished + bests)
    prize = [ev.collected(inst, ev.state_from_routes(inst, routes))[0] for routes in bests]
    assert prize[:RESTART_GENERATIONS] == sorted(prize[:RESTART_GENERATIONS])  # a run's best only grows
    assert bests[RESTART_GENERATIONS] != bests[RESTART_GENERATIONS - 1]  # a new run, another plan


def test_the_runs_start_from_different_random_plans_and_repeat_for_a_seed():
    problem, inst = scatter()

    def starts(seed: int) -> list:
        restarted, rng, plans = RestartWalk(inst), np.random.default_rng(seed), []
        for t in range(1, 3 * RESTART_GENERATIONS + 1):
            restarted.step(t, lambda current, best, stale: None, rng, np.inf)  # no steps: the start
            plans.append(ev.routes_of(restarted.current))
        return plans

    plans = starts(1)
    assert plans[:RESTART_GENERATIONS] == [plans[0]] * RESTART_GENERATIONS
    firsts = plans[::RESTART_GENERATIONS]
    assert len({str(p) for p in firsts}) == 3 and all(check_routes(problem, p) == [] for p in firsts)
    assert starts(1) == plans and starts(2) != plans
    assert run(inst, RESTART_GENERATIONS + 1, seed=1) == run(inst, RESTART_GENERATIONS + 1, seed=1)
