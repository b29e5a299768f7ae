"""The restart walk: independent short runs from fresh random plans inside one search."""

import numpy as np

from uav_fleet_planner.core.problem import Problem, check_routes
from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.local_search import ils
from uav_fleet_planner.core.search.restart import RESTART_GENERATIONS, RestartWalk


def scatter(seed: int = 0) -> tuple[Problem, tuple]:
    """40 random nodes, two UAVs from the origin to (100, 100) that reach about half of them."""
    rng = np.random.default_rng(seed)
    problem = Problem(xy=rng.uniform(0, 100, (40, 2)), prize=rng.integers(1, 5, 40), service=np.zeros(40),
                      start_xy=[[0, 0]] * 2, end_xy=[100, 100], speed=1.0, budget=220.0)
    return problem, ev.make_instance(problem)


def walk(inst: tuple):
    """20 ILS steps of the walk's own stream and weights per generation."""
    def steps(current, best, stale, weights, seed):
        ils(inst, current, best, stale, weights, False, 20, 8, 0.02, 2000, np.inf, seed)
    return steps


def run(inst: tuple, generations: int, seed: int, steps=None) -> tuple[list, list]:
    """The walk over ``generations`` generations: its current routes at the start of each
    generation's steps, and its best routes after them."""
    restarted, starts, bests = RestartWalk(inst, np.random.default_rng(seed)), [], []
    steps = walk(inst) if steps is None else steps

    def recorded(current, best, stale, weights, s):
        starts.append(ev.routes_of(current))
        steps(current, best, stale, weights, s)

    for _ in range(generations):
        restarted.step(recorded, np.inf)
        bests.append(ev.routes_of(restarted.best))
    return starts, bests


def test_a_run_lasts_a_period_improving_its_best_then_starts_from_a_new_plan():
    problem, inst = scatter()
    starts, bests = run(inst, 2 * RESTART_GENERATIONS + 1, seed=1)
    assert all(check_routes(problem, routes) == [] for routes in starts + bests)
    prize = [ev.collected(inst, ev.state_from_routes(inst, routes))[0] for routes in bests]
    first = prize[:RESTART_GENERATIONS]
    assert first == sorted(first) and first[-1] > first[0]  # a run's best grows, and does grow
    for p in (RESTART_GENERATIONS, 2 * RESTART_GENERATIONS):  # a new run from another plan
        assert starts[p] not in (starts[p - 1], bests[p - 1])


def test_the_runs_start_from_random_plans_of_the_walks_own_stream_and_repeat_for_a_seed():
    problem, inst = scatter()
    idle = run(inst, 4 * RESTART_GENERATIONS, seed=1, steps=lambda *args: None)[0]  # no steps: the starts
    assert idle[:RESTART_GENERATIONS] == [idle[0]] * RESTART_GENERATIONS
    firsts = idle[::RESTART_GENERATIONS]
    assert len({str(p) for p in firsts}) >= 3 and all(check_routes(problem, p) == [] for p in firsts)
    assert run(inst, 4 * RESTART_GENERATIONS, seed=1, steps=lambda *args: None)[0] == idle
    assert run(inst, 4 * RESTART_GENERATIONS, seed=2, steps=lambda *args: None)[0] != idle
    assert run(inst, RESTART_GENERATIONS + 1, seed=1) == run(inst, RESTART_GENERATIONS + 1, seed=1)
