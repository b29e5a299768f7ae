"""The search front door: :func:`solve` dispatches on ``algorithm`` and ``mode``.

- ``algorithm="paper"``: section 3 / Algorithm 1 as written (:func:`de.paper_de`);
- ``algorithm="memetic"`` (default): DE with local search, ILS and warm starts
  (:func:`de.memetic_de`).

``mode="non_collaborative"``: UAV ``k`` only visits ``groups[k]``. ``mode="collaborative"``: the
groups are only the starting assignment. Without groups, nodes are split by k-means on their
positions, clusters matched to UAVs by start/end distance.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import linear_sum_assignment

from . import evaluate as ev
from .cost import time_difference, total_cost, vehicle_costs
from .de import memetic_de, paper_de
from ..airspace import warm_up as airspace_warm_up
from ..problem import Problem, Routes
from ..stop import FirstOf, MaxIterations, StoppingCriterion
from .settings import Algorithm, Mode, SearchSettings
from .stages import Stages

__all__ = ["Algorithm", "GenerationRecord", "Mode", "SearchResult", "SearchSettings", "Stages", "solve", "warm_up"]


@dataclass
class GenerationRecord:
    """The best plan's indices after one generation (Figs. 8-9)."""

    generation: int
    total_cost: float
    vehicle_cost: list[float]
    violation: list[float]
    time_difference: list[float]


@dataclass
class SearchResult:
    """Best routes found, per-generation history, wall time in seconds, generations run and the
    seconds of each stage of the search."""

    routes: Routes
    history: list[GenerationRecord] = field(default_factory=list)
    wall_time: float = 0.0
    generations: int = 0
    stages: Stages = field(default_factory=Stages)


def default_groups(problem: Problem, seed: int = 0) -> list[list[int]]:
    """Partition the nodes into ``q`` spatial clusters, one per UAV (k-means on positions, clusters
    matched to UAVs by the distance of their centre to the UAV's start and end)."""
    from sklearn.cluster import KMeans  # seconds to import: only where groups are made

    n, q = problem.n, problem.q
    if n <= q:
        return [[v] if v < n else [] for v in range(q)]
    km = KMeans(n_clusters=q, n_init=4, random_state=seed).fit(problem.xy)
    centre = km.cluster_centers_
    gap = np.hypot(*(centre[:, None] - problem.start_xy[None]).transpose(2, 0, 1))
    gap += np.hypot(*(centre[:, None] - problem.end_xy[None]).transpose(2, 0, 1))
    cluster, uav = linear_sum_assignment(gap)
    groups: list[list[int]] = [[] for _ in range(q)]
    for c, k in zip(cluster, uav):
        groups[k] = [int(v) for v in np.flatnonzero(km.labels_ == c)]
    return groups


def group_mask(problem: Problem, groups: list[list[int]]) -> np.ndarray:
    """(q, n) mask: UAV ``k`` may visit the nodes of ``groups[k]``."""
    mask = np.zeros((problem.q, problem.n), dtype=np.bool_)
    for k, g in enumerate(groups):
        mask[k, np.asarray(g, dtype=int)] = True
    return mask


def repair(inst: tuple, routes: Routes) -> tuple:
    """A feasible state from arbitrary routes: drop invalid, repeated and disallowed nodes, then
    least-priority nodes of routes over budget."""
    n, allowed = len(inst[1]), inst[6]
    seen: set[int] = set()
    clean: Routes = []
    for k in range(allowed.shape[0]):
        route = routes[k] if k < len(routes) else []
        kept = [int(v) for v in route if 0 <= int(v) < n and int(v) not in seen and allowed[k, int(v)]]
        seen.update(kept)
        clean.append(kept)
    state = ev.state_from_routes(inst, clean)
    for k in range(len(clean)):
        ev.drop_least_priority(inst, state, k)
    return state


def solve(
    problem: Problem,
    settings: SearchSettings,
    groups: list[list[int]] | None = None,
    warm_start: Routes | None = None,
    stop: StoppingCriterion | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> SearchResult:
    """Plan routes for ``problem``; the routes pass :func:`check_routes` (a UAV that cannot even
    fly straight from its start to its end within budget gets an empty route).

    Runs until ``settings.generations``, ``settings.time_limit`` or ``stop`` ends it, and calls
    ``progress(generation, best_total_cost)`` after every generation. Anytime: when the time
    limit passes, even inside the first greedy construction, the best feasible plan so far is
    returned (at worst the empty one).
    """
    started = time.perf_counter()
    deadline = np.inf if settings.time_limit is None else started + settings.time_limit
    rng = np.random.default_rng(settings.seed)
    stages = Stages()
    collaborative = settings.mode is Mode.COLLABORATIVE
    if groups is None and (settings.algorithm is Algorithm.PAPER or not collaborative):
        with stages.time("groups"):
            groups = default_groups(problem, settings.seed)
    with stages.time("distance matrix"):
        allowed = None if collaborative else group_mask(problem, groups)
        inst = ev.make_instance(problem, allowed)
    criteria = [MaxIterations(settings.generations)] if settings.generations is not None else []
    criterion = FirstOf(*criteria, *([stop] if stop else []))
    history: list[GenerationRecord] = []
    done = [0]

    def on_generation(t: int, state: tuple) -> bool:
        routes = ev.routes_of(state)
        cost = total_cost(problem, routes, settings.mode)
        t_diff = time_difference(problem, routes)
        history.append(GenerationRecord(
            generation=t,
            total_cost=cost,
            vehicle_cost=vehicle_costs(problem, routes, settings.mode).tolist(),
            violation=np.maximum(-t_diff, 0.0).tolist(),
            time_difference=t_diff.tolist(),
        ))
        done[0] = t
        if progress is not None:
            progress(t, cost)
        return criterion(cost) or time.perf_counter() >= deadline

    if problem.n == 0:
        best = ev.empty_state(0, problem.q, inst)
        on_generation(0, best)
        candidates = [best]
    elif settings.algorithm is Algorithm.PAPER:
        with stages.time("generations"):
            best = paper_de(problem, inst, groups, collaborative, settings.population,
                            settings.generations, settings.f_m, settings.f_c, rng, on_generation)
        candidates = [best]
    else:
        with stages.time("construction"):
            seeds = []
            if warm_start is not None:
                seeds.append(repair(inst, warm_start))
            start = ev.empty_state(problem.n, problem.q, inst)
            if groups is not None and collaborative:
                grouped = inst[:6] + (group_mask(problem, groups),) + inst[7:]
                ev.insert_unvisited(grouped, start, np.ones(problem.n), 1.0, deadline)
            ev.insert_unvisited(inst, start, np.ones(problem.n), 1.0, deadline)
            seeds.append(start)
            candidates = [ev.copy_state(s) for s in seeds]
        best = memetic_de(problem, inst, seeds, settings.population, settings.f_m, settings.f_c,
                          rng, on_generation, deadline, stages)
        candidates.append(best)
    routes = min((ev.routes_of(s) for s in candidates), key=lambda r: total_cost(problem, r, settings.mode))
    return SearchResult(routes=routes, history=history, wall_time=time.perf_counter() - started,
                        generations=done[0], stages=stages)


def warm_up() -> None:
    """Load every compiled kernel (from numba's cache, or compile it) by solving a tiny problem
    with each algorithm and mode and testing one leg against a no-fly zone, so that a later time
    limit is not charged for it."""
    tiny = Problem(xy=[[1, 0], [1, 1], [0, 1], [2, 1], [2, 0]], prize=[1, 2, 3, 2, 1], service=[0.1] * 5,
                   start_xy=[[0, 0], [0, 0]], end_xy=[0, 0], speed=1.0, budget=4.0, name="warm-up")
    for algorithm in Algorithm:
        for mode in Mode:
            solve(tiny, SearchSettings(algorithm=algorithm, mode=mode, population=4, generations=3))
    airspace_warm_up()  # the paths around no-fly zones
