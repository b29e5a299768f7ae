"""Differential evolution over random keys: the operators of section 3 and the two DE loops.

Encoding (eqs. 6-7): an individual is a real vector ``x`` with one key per visit node; a row of
the population matrix is ``chi_{i,t}``.

- ``paper_de``: section 3 / Algorithm 1 as written. UAV ``j`` flies its group's nodes in
  ascending key order and drops least-priority nodes until the route fits (T_max - reserve); in
  collaborative mode :func:`collaboration.collaborate` then lets UAVs with spare time take the
  nearest abandoned nodes. Selection (eq. 12) is per UAV on ``Q(U_j)`` in non-collaborative
  mode (each UAV optimises its own group) and on the fleet's ``Q_total`` in collaborative mode.
- ``memetic_de``: the project's planner. Keys bias a greedy insertion (node ``v`` is ranked by
  ``prize * (0.5 + x_v) / extra time``), each decoded trial is improved by local search and a
  short iterated local search (ruin & recreate) before selection, and the keys are written back
  from the improved plan. Three quarters of the trials are instead made by route exchange
  (:mod:`crossover`): member ``i`` takes a few neighbouring routes of another random member,
  recreated and improved the same way; selection is the same. Two elite ILS walks continue
  every generation: a tight one that jumps to every new best plan and accepts a step losing at
  most 0.5 % of the best prize, and a drifting one (2 %, restarting only after long stalls)
  that can leave the best plan's basin. The routes of every trial and walk go to a route pool;
  once the tight walk stalls, a set-packing MILP over the pool (:mod:`route_pool`) joins routes
  of plans that never met into a better plan, when there is one. While the tight walk stalls,
  a restart walk (:mod:`restart`), short independent runs from fresh random plans on a random
  stream of their own, feeds the pool routes of other basins.

Paper ambiguities and the choices made here:

- eq. 8 defines a donor as a random convex combination of three members but eq. 9 writes the
  mutant on ``chi_r3``; the donor is used as the base: ``donor + F_M (chi_r1 - chi_r2)``, with
  ``r1, r2, r3`` distinct and different from ``i``;
- eq. 10 is read as binomial crossover (gene ``j'`` comes from the mutant when
  ``alpha_j' <= F_c`` or ``j' = j_rand``) and eq. 11 as a blend for the other genes:
  ``beta chi + (1 - beta) mutant`` with ``beta ~ U[0, 1]``; every gene gets ``e ~ N(0, 0.01)``;
- eq. 12 and Algorithm 1 lines 18/27 keep the vector with the *larger* ``Q_total``, which
  contradicts "the best fitted solutions ... are selected" for a minimised cost; the lower cost
  wins. Line 1 of eq. 12 picks between mutant and parent, line 2 between trial and parent; the
  next parent is the best of the three;
- Algorithm 1 nests the generation loop inside the individual loop; generations are the outer
  loop here (standard DE), which is what Figs. 8-9 plot.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np
from numba import njit

from . import evaluate as ev
from .collaboration import collaborate
from .crossover import route_exchange
from .restart import RestartWalk
from .cost import DIFF_WEIGHT, VIOLATION_WEIGHT, prize_weight
from .local_search import RESEED_STALL, ils, local_search, ruin_weights
from .route_pool import RoutePool
from .stages import Stages
from ..problem import Problem

#: Standard deviation of the crossover error term ``e`` of eq. 11 (keys live in [0, 1]).
CROSSOVER_NOISE = 0.01
#: ILS steps spent on every memetic trial, and on the tight and the drifting elite walk per
#: generation.
TRIAL_ILS = 10
ELITE_ILS = 400
DRIFT_ILS = 100
#: ILS steps of the restart walk (:mod:`restart`) per generation in which it runs.
RESTART_ILS = 100
#: An elite walk restarts from the best plan after this many steps without improvement.
RESTART = 2000
#: Fraction of the best prize a worse ILS step may lose and still be accepted: in the trials'
#: short ILS and the drifting elite walk, which can leave the best plan's basin; and in the tight
#: elite walk, which stays near the best plan it refines (and jumps to every new best).
ACCEPT_GAP = 0.02
WALK_ACCEPT_GAP = 0.005
#: Most nodes one ruin step abandons (also capped at n / 5).
MAX_REMOVE = 20
#: Share of the memetic trials made by route exchange of two members instead of from DE keys.
ROUTE_EXCHANGE = 0.75

#: The route pool's set-packing MILP (:mod:`route_pool`) runs once the tight elite walk has gone a
#: generation without a new best and the pool has this many new routes; every run that finds no
#: better plan doubles the count, so MILPs get rarer while they find nothing.
RECOMBINE_BATCH = 200
#: Seconds one MILP may take in a timed run, and at most this share of the search's time limit
#: (one MILP of a 1 s plan took half of it and found nothing); without a time limit it ends on
#: its node limit instead, so the plan stays the same for the same seed.
RECOMBINE_TIME = 1.0
RECOMBINE_SHARE = 0.1

#: ``on_generation(t, best_state) -> stop?``
OnGeneration = Callable[[int, tuple], bool]


def mutate(X: np.ndarray, f_m: float, rng: np.random.Generator) -> np.ndarray:
    """Mutants of eqs. 8-9: random convex donor of three members plus ``F_M`` times a difference."""
    P = len(X)
    M = np.empty_like(X)
    for i in range(P):
        r = rng.choice(P - 1, size=3, replace=False)
        r = r + (r >= i)
        lam = rng.random(3)
        lam = lam / lam.sum() if lam.sum() > 0 else np.full(3, 1 / 3)
        donor = lam @ X[r]
        M[i] = donor + f_m * (X[r[0]] - X[r[1]])
    return M


def crossover(X: np.ndarray, M: np.ndarray, f_c: float, rng: np.random.Generator) -> np.ndarray:
    """Trials of eqs. 10-11: binomial choice of mutant genes, blend elsewhere, plus noise ``e``."""
    P, n = X.shape
    take = rng.random((P, n)) <= f_c
    take[np.arange(P), rng.integers(0, n, size=P)] = True
    beta = np.where(take, 0.0, rng.random((P, n)))
    return (1.0 - beta) * M + beta * X + rng.normal(0.0, CROSSOVER_NOISE, (P, n))


@njit(cache=True)
def decode_groups(inst, keys, members, ptr):
    """Section 3 decoding: UAV ``k`` flies group ``k`` in ascending key order, then drops the
    least-priority nodes until its route fits the budget."""
    n, q = len(inst[1]), len(inst[3])
    state = ev.empty_state(n, q, inst)
    rt, rl = state[0], state[1]
    for k in range(q):
        nodes = members[ptr[k] : ptr[k + 1]]
        order = nodes[np.argsort(keys[nodes], kind="mergesort")]
        L = len(order)
        rt[k, 1 : L + 1] = order
        rt[k, L + 1] = n + q + k
        rl[k] = L
        ev.refresh(inst, state, k)
        ev.drop_least_priority(inst, state, k)
    return state


@njit(cache=True)
def uav_costs(inst, state, group_of, collaborative, w_prize):
    """(q,) ``Q(U_j)`` of :mod:`cost`, plus (non-collaborative) the uncollected priority of each
    UAV's own group, and the uncollected priority of the whole plan."""
    D, prize, speed, budget = inst[0], inst[1], inst[3], inst[4]
    rt, rl, dur, where = state[0], state[1], state[2], state[3]
    q = len(rl)
    cost = np.zeros(q)
    for k in range(q):
        dist = 0.0
        for p in range(rl[k] + 1):
            dist += D[rt[k, p], rt[k, p + 1]]
        t_diff = budget[k] - dur[k]
        cost[k] = dist / speed[k] + VIOLATION_WEIGHT * w_prize * max(-t_diff, 0.0)
        if collaborative:
            cost[k] += DIFF_WEIGHT * max(t_diff, 0.0)
    uncollected = 0.0
    for v in range(len(where)):
        if where[v] < 0:
            uncollected += prize[v]
            if not collaborative and group_of[v] >= 0:
                cost[group_of[v]] += w_prize * prize[v]
    return cost, uncollected


def paper_de(
    problem: Problem,
    inst: tuple,
    groups: list[list[int]],
    collaborative: bool,
    population: int,
    generations: int,
    f_m: float,
    f_c: float,
    rng: np.random.Generator,
    on_generation: OnGeneration,
) -> tuple:
    """Algorithm 1: DE with eq. 12 selection, per UAV or on the fleet's total; returns the best
    plan (a state)."""
    n, q = problem.n, problem.q
    members = np.array([v for g in groups for v in g], dtype=np.int64)
    ptr = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
    group_of = np.full(n, -1, dtype=np.int64)
    group_of[members] = np.repeat(np.arange(q), np.diff(ptr))
    gene_uav = np.where(group_of >= 0, group_of, 0)
    w_prize = prize_weight(problem)
    P = max(population, 4)

    def evaluate(X: np.ndarray) -> np.ndarray:
        """(P, q) block costs: per UAV, or the fleet total repeated in every column."""
        C = np.empty((len(X), q))
        for i, x in enumerate(X):
            state = decode(x)
            cost, uncollected = uav_costs(inst, state, group_of, collaborative, w_prize)
            C[i] = cost.sum() + w_prize * uncollected if collaborative else cost
        return C

    def decode(x: np.ndarray) -> tuple:
        state = decode_groups(inst, x, members, ptr)
        if collaborative:
            collaborate(inst, state)
        return state

    def best_state(X: np.ndarray, C: np.ndarray) -> tuple:
        return decode(X[int(np.argmin(C.sum(axis=1)))])

    X = rng.random((P, n))
    C = evaluate(X)
    if on_generation(0, best_state(X, C)):
        return best_state(X, C)
    for t in range(1, generations + 1):
        M = mutate(X, f_m, rng)
        CM = evaluate(M)
        keep_m = CM < C  # eq. 12, line 1 (per block)
        Md = np.where(keep_m[:, gene_uav], M, X)
        CMd = np.where(keep_m, CM, C)
        T = crossover(X, Md, f_c, rng)
        CT = evaluate(T)
        stack = np.stack([C, CMd, CT])  # parent, selected mutant, trial
        pick = np.argmin(stack, axis=0)  # eq. 12, line 2 and the next parent
        X = np.stack([X, Md, T])[pick[:, gene_uav], np.arange(P)[:, None], np.arange(n)[None, :]]
        C = np.take_along_axis(stack, pick[None], axis=0)[0]
        if on_generation(t, best_state(X, C)):
            break
    return best_state(X, C)


def write_back(state: tuple, keys: np.ndarray) -> np.ndarray:
    """Keys after local search: pulled towards 1 for visited nodes, towards 0 for abandoned ones."""
    return 0.5 * np.clip(keys, 0.0, 1.0) + 0.5 * (state[3] >= 0)


def decode_keys(inst: tuple, keys: np.ndarray, deadline: float) -> tuple:
    """Memetic decoding: greedy insertion biased by the keys, then local search."""
    n, q = len(inst[1]), len(inst[3])
    state = ev.empty_state(n, q, inst)
    ev.insert_unvisited(inst, state, 0.5 + np.clip(keys, 0.0, 1.0), 1.0, deadline)
    local_search(inst, state, deadline)
    return state


def memetic_de(
    problem: Problem,
    inst: tuple,
    seeds: list[tuple],
    population: int,
    f_m: float,
    f_c: float,
    rng: np.random.Generator,
    on_generation: OnGeneration,
    deadline: float,
    stages: Stages | None = None,
) -> tuple:
    """Memetic DE: keys -> greedy decode (or route exchange with another member) ->
    LS -> short ILS -> greedy selection (eq. 12), while a tight and a drifting elite ILS walk
    continue from generation to generation. ``seeds`` are feasible plans put into
    the first population (warm starts, groups); generation 0 reports the best of them before any
    search. Returns the best plan; anytime: all work stops at ``deadline`` (perf_counter).
    ``stages`` gets the seconds of the population, its first local search, the trials, the elite
    walks, the restart walk and the route pool."""
    stages = Stages() if stages is None else stages
    n = problem.n
    max_remove = int(np.clip(n // 5, 2, MAX_REMOVE))
    milp_time = min(RECOMBINE_TIME, RECOMBINE_SHARE * (deadline - time.perf_counter()))

    def rank(state: tuple) -> tuple[float, float]:
        prize, duration = ev.collected(inst, state)
        return prize, -duration

    def improves(a: tuple, b: tuple) -> bool:
        return ev.better(*ev.collected(inst, a), *ev.collected(inst, b))

    weights = ruin_weights()  # the ILS's adaptive ruin-operator weights, kept across calls
    walk_stale = np.zeros(1, dtype=np.int64)  # tight elite walk's steps since a new best
    drift_stale = np.zeros(1, dtype=np.int64)  # drifting elite walk's steps since a new best

    def run_ils(current: tuple, best: tuple, stale: np.ndarray, iterations: int, restart: int,
                accept_gap: float) -> None:
        ils(inst, current, best, stale, weights, walk_stale[0] >= RESEED_STALL, iterations, max_remove,
            accept_gap, restart, deadline, int(rng.integers(2**31)))

    def exchange_routes(a: tuple, b: tuple) -> tuple:
        """A child of ``a`` with 1 to q / 2 neighbouring routes of ``b``, recreated and improved."""
        used = np.flatnonzero(b[1] > 0)
        if not len(used):  # b sends no UAV (or there is none): nothing to take
            return ev.copy_state(a)
        k0 = int(rng.choice(used))
        child = route_exchange(inst, a, b, k0, int(rng.integers(1, max(problem.q // 2, 1) + 1)))
        ev.insert_unvisited(inst, child, 0.5 + rng.random(n), 1.0, deadline)
        local_search(inst, child, deadline)
        return child

    best = ev.copy_state(max(seeds, key=rank))
    if on_generation(0, best):
        return best
    pop = list(seeds)
    with stages.time("population"):
        while len(pop) < max(population, 4) and time.perf_counter() < deadline:
            pop.append(ev.empty_state(n, problem.q, inst))
            ev.insert_unvisited(inst, pop[-1], 0.5 + rng.random(n), 1.0, deadline)
    with stages.time("first local search"):
        for s in pop:
            local_search(inst, s, deadline)
            if improves(s, best):
                ev.assign_state(best, s)
    X = np.array([write_back(s, rng.random(n)) for s in pop])
    walker, drifter = ev.copy_state(best), ev.copy_state(best)
    restarted = RestartWalk(inst, np.random.default_rng(rng.bit_generator.seed_seq.spawn(1)[0]))
    pool = RoutePool(inst)
    batch = RECOMBINE_BATCH
    for s in pop:
        pool.add(s)
    t = 0
    while True:
        t += 1
        trials_started = time.perf_counter()
        T = crossover(X, mutate(X, f_m, rng), f_c, rng) if len(pop) >= 4 else X[:0]
        for i, keys in enumerate(T):
            if time.perf_counter() >= deadline:
                break
            if rng.random() < ROUTE_EXCHANGE:
                trial = exchange_routes(pop[i], pop[(i + 1 + rng.integers(len(pop) - 1)) % len(pop)])
            else:
                trial = decode_keys(inst, keys, deadline)
            trial_best = ev.copy_state(trial)
            run_ils(trial, trial_best, np.zeros(1, dtype=np.int64), TRIAL_ILS, TRIAL_ILS, ACCEPT_GAP)
            pool.add(trial_best)
            if improves(trial_best, pop[i]):  # eq. 12
                pop[i], X[i] = trial_best, write_back(trial_best, keys)
                if improves(trial_best, best):
                    ev.assign_state(best, trial_best)
                    ev.assign_state(walker, trial_best)
        stages.add("trials", time.perf_counter() - trials_started)
        before = ev.copy_state(best)
        with stages.time("elite walks"):
            run_ils(walker, best, walk_stale, ELITE_ILS, RESTART, WALK_ACCEPT_GAP)
            run_ils(drifter, best, drift_stale, DRIFT_ILS, RESTART, ACCEPT_GAP)
        with stages.time("restart walk"):
            if walk_stale[0] >= RESEED_STALL:  # the tight walk stalls: a run in another basin
                restarted.step(lambda current, own_best, stale, own_weights, seed: ils(
                    inst, current, own_best, stale, own_weights, False, RESTART_ILS, max_remove, ACCEPT_GAP,
                    RESTART, deadline, seed), deadline)
                pool.add(restarted.best)
                if improves(restarted.best, best):
                    ev.assign_state(best, restarted.best)
                    ev.assign_state(walker, restarted.best)
        with stages.time("route pool"):
            pool.add(walker)
            pool.add(drifter)
            if walk_stale[0] >= RESEED_STALL and pool.new >= batch:
                limit = None if deadline == np.inf else min(deadline - time.perf_counter(), milp_time)
                packed = pool.recombine(ev.collected(inst, best)[0], limit)
                if packed is not None:
                    local_search(inst, packed, deadline)
                if packed is not None and improves(packed, best):
                    ev.assign_state(best, packed)
                    ev.assign_state(walker, packed)
                else:
                    batch *= 2
        if improves(best, before):
            worst = min(range(len(pop)), key=lambda i: rank(pop[i]))
            pop[worst], X[worst] = ev.copy_state(best), write_back(best, X[worst])
        if on_generation(t, best) or time.perf_counter() >= deadline:
            return best
