"""solve(): brute-force optimum on a tiny instance, feasibility, determinism, groups, warm starts."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from uav_fleet_planner.core.search.cost import prize_weight, total_cost
from uav_fleet_planner.core.problem import Problem, check_routes
from uav_fleet_planner.core.search import SearchResult, SearchSettings, default_groups, solve
from uav_fleet_planner.core.stop import MaxRuntime

FIXTURE = Path(__file__).parents[1] / "fixtures" / "search_tiny.json"


def tiny() -> Problem:
    return Problem(**json.loads(FIXTURE.read_text()))


def clustered(n: int = 60, q: int = 3, seed: int = 0) -> Problem:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(300, 3100, (5, 2))
    xy = centres[rng.integers(0, 5, n)] + rng.normal(0, 250, (n, 2))
    return Problem(xy=xy, prize=rng.integers(1, 6, n), service=rng.uniform(40, 80, n),
                   start_xy=np.tile([0.0, 0.0], (q, 1)), end_xy=[3400.0, 3400.0],
                   speed=10.0, budget=1800.0, fixed_time=30.0, name="clustered")


def best_orders(problem: Problem, k: int, nodes: tuple[int, ...]) -> list[int]:
    return list(min(itertools.permutations(nodes), key=lambda r: problem.route_distance(k, r)))


def brute_force(problem: Problem, mode: str, groups=None) -> float:
    """Lowest total cost over every assignment (node -> UAV or abandoned) and every visit order."""
    best = np.inf
    for owner in itertools.product(range(-1, problem.q), repeat=problem.n):
        if groups is not None and any(o >= 0 and v not in groups[o] for v, o in enumerate(owner)):
            continue
        routes = [best_orders(problem, k, tuple(v for v, o in enumerate(owner) if o == k))
                  for k in range(problem.q)]
        if not check_routes(problem, routes):
            best = min(best, total_cost(problem, routes, mode))
    return best


@pytest.fixture(scope="module")
def optimum() -> float:
    return brute_force(tiny(), "collaborative")


def test_memetic_finds_brute_force_optimum(optimum):
    problem = tiny()
    result = solve(problem, SearchSettings(population=6, generations=5))
    assert not check_routes(problem, result.routes)
    assert total_cost(problem, result.routes, "collaborative") == pytest.approx(optimum, abs=1e-6)


def test_paper_finds_brute_force_optimum_within_groups():
    problem = tiny()
    groups = [[0, 2, 3, 5], [1, 4, 6]]
    expected = brute_force(problem, "non_collaborative", groups)
    result = solve(problem, SearchSettings(algorithm="paper", mode="non_collaborative",
                                           population=20, generations=60), groups=groups)
    assert not check_routes(problem, result.routes)
    assert total_cost(problem, result.routes, "non_collaborative") == pytest.approx(expected, abs=1e-6)


def test_optimum_is_not_trivial(optimum):
    """The tiny instance forces choices: some node must be abandoned, and collaboration pays."""
    problem = tiny()
    assert optimum >= prize_weight(problem) * problem.prize.min()  # some priority is left
    groups = [[0, 2, 3, 5], [1, 4, 6]]
    assert brute_force(problem, "collaborative", groups) > optimum


@pytest.mark.parametrize("algorithm", ["paper", "memetic"])
@pytest.mark.parametrize("mode", ["collaborative", "non_collaborative"])
def test_feasible_deterministic_and_recorded(algorithm, mode):
    problem = clustered()
    settings = SearchSettings(algorithm=algorithm, mode=mode, population=6, generations=3, seed=7)
    first, second = solve(problem, settings), solve(problem, settings)
    assert isinstance(first, SearchResult)
    assert not check_routes(problem, first.routes)
    assert first.routes == second.routes
    assert first.generations == 3 and [h.generation for h in first.history] == [0, 1, 2, 3]
    costs = [h.total_cost for h in first.history]
    # the best plan never gets worse: in Q_total for the paper's DE (its selection), in collected
    # prize for the memetic one (its objective is prize first, then total time, not Q_total)
    judged = costs if algorithm == "paper" else [h.total_cost - sum(h.vehicle_cost) for h in first.history]
    assert all(later <= earlier + 1e-6 for earlier, later in zip(judged, judged[1:]))  # float sums
    assert costs[-1] == pytest.approx(total_cost(problem, first.routes, mode))
    last = first.history[-1]
    assert len(last.vehicle_cost) == len(last.violation) == len(last.time_difference) == problem.q
    assert all(v == 0 for v in last.violation)


@pytest.mark.parametrize("algorithm", ["paper", "memetic"])
def test_non_collaborative_respects_groups(algorithm):
    problem = clustered(seed=1)
    groups = default_groups(problem)
    result = solve(problem, SearchSettings(algorithm=algorithm, mode="non_collaborative",
                                           population=6, generations=3), groups=groups)
    for k, route in enumerate(result.routes):
        assert route and set(route) <= set(groups[k])


def test_groups_none_partitions_every_node():
    problem = clustered(seed=2)
    groups = default_groups(problem)
    assert sorted(v for g in groups for v in g) == list(range(problem.n))


def test_warm_start_never_worse():
    problem = clustered(seed=3)
    warm = solve(problem, SearchSettings(population=4, generations=2, seed=1)).routes
    warm_cost = total_cost(problem, warm, "collaborative")
    for seed in range(3):
        result = solve(problem, SearchSettings(population=4, generations=1, seed=seed), warm_start=warm)
        assert total_cost(problem, result.routes, "collaborative") <= warm_cost + 1e-9


def test_infeasible_warm_start_is_repaired():
    problem = clustered(seed=4)
    warm = [list(range(problem.n)), [0, 0, -5, 10**6], []]
    result = solve(problem, SearchSettings(population=4, generations=1), warm_start=warm)
    assert not check_routes(problem, result.routes)


def test_memetic_beats_paper():
    problem = clustered(seed=5)
    costs = {alg: total_cost(problem, solve(problem, SearchSettings(algorithm=alg, population=8,
                                                                    generations=5)).routes,
                             "collaborative") for alg in ("paper", "memetic")}
    assert costs["memetic"] < costs["paper"]


def test_time_limit_and_stop_criterion_are_respected():
    """The time limit, not the 10**6 generations, ends the run (with a feasible plan); a stopping
    criterion ends it at the generation it says so (its clock: 0.1 s per generation)."""
    problem = clustered(n=150, q=4, seed=6)
    result = solve(problem, SearchSettings(generations=10**6, time_limit=1.0))
    assert result.generations < 10**6 and not check_routes(problem, result.routes)
    ticks = iter(0.1 * i for i in range(10**6))
    result = solve(problem, SearchSettings(algorithm="paper", generations=10**6),
                   stop=MaxRuntime(0.45, clock=lambda: next(ticks)))
    # generation 0 starts the clock at 0 s and reads 0.1 s; each later one reads 0.1 s more
    assert result.generations == 4 and [r.generation for r in result.history] == [0, 1, 2, 3, 4]


def test_progress_is_called_every_generation():
    calls = []
    solve(tiny(), SearchSettings(population=4, generations=2), progress=lambda t, c: calls.append((t, c)))
    assert [t for t, _ in calls] == [0, 1, 2] and all(np.isfinite(c) for _, c in calls)


@pytest.mark.parametrize("algorithm", ["paper", "memetic"])
def test_unreachable_end_gives_empty_routes(algorithm):
    problem = Problem(xy=[[1, 1]], prize=[1], service=[0], start_xy=[[0, 0]], end_xy=[10, 0],
                      speed=1.0, budget=5.0)
    result = solve(problem, SearchSettings(algorithm=algorithm, population=4, generations=1))
    assert result.routes == [[]]


@pytest.mark.parametrize("algorithm", ["paper", "memetic"])
def test_no_nodes(algorithm):
    problem = Problem(xy=np.zeros((0, 2)), prize=[], service=[], start_xy=[[0, 0]] * 2,
                      end_xy=[1, 0], speed=1.0, budget=5.0)
    result = solve(problem, SearchSettings(algorithm=algorithm))
    assert result.routes == [[], []] and len(result.history) == 1


def test_route_pool_recombination_runs_and_keeps_the_plan_seeded(monkeypatch):
    """A run ended by generations recombines its route pool (the MILP has no time limit then) and
    gives the same routes for the same seed."""
    from uav_fleet_planner.core.search.route_pool import RoutePool

    calls = []
    recombine = RoutePool.recombine

    def counted(pool, incumbent, time_limit=None):
        calls.append((len(pool.routes), time_limit))
        return recombine(pool, incumbent, time_limit)

    monkeypatch.setattr(RoutePool, "recombine", counted)
    problem = clustered(n=80)
    settings = SearchSettings(population=6, generations=12, seed=3)
    first = solve(problem, settings)
    runs = list(calls)
    assert runs and all(limit is None and size >= 200 for size, limit in runs)
    assert solve(problem, settings).routes == first.routes and calls[len(runs):] == runs
    assert not check_routes(problem, first.routes)


def test_the_stages_of_a_plan_cover_its_time_and_leave_it_deterministic():
    """The memetic search's stages are timed in order and sum to no more than its wall time; two
    runs of the same seed and generation cap, timed stage by stage, give the same plan."""
    import time

    problem = clustered(n=80, q=4, seed=1)
    settings = SearchSettings(population=6, generations=4, seed=3)
    t0 = time.perf_counter()
    first = solve(problem, settings)
    took = time.perf_counter() - t0
    second = solve(problem, settings)
    assert first.routes == second.routes
    assert list(first.stages.seconds) == ["distance matrix", "construction", "population", "first local search",
                                          "trials", "elite walks", "restart walk", "route pool"]
    assert list(second.stages.seconds) == list(first.stages.seconds)
    assert sum(first.stages.seconds.values()) <= first.wall_time <= took
    assert first.stages.summary(2.0).startswith("of the 2.00 s limit: distance matrix ")
