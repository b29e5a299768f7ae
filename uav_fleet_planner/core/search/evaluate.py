"""Numba-compiled evaluation kernels shared by both planners.

A solution lives in a *state* tuple of arrays so compiled code can change it in place:

- ``rt`` (q, n + 2): row ``k`` is ``start_k, v_1 .. v_L, end_k`` in *extended* node ids, where
  visit nodes are ``0..n-1``, vehicle ``k`` starts at ``n + k`` and ends at ``n + q + k``;
- ``rl`` (q,): route lengths ``L``; ``dur`` (q,): route durations (fixed + travel + service);
- ``where`` (n,): vehicle visiting each node (-1 when abandoned); ``pos`` (n,): its position.

An *instance* tuple carries the data: extended distances ``D``, ``prize``, ``service``, per
vehicle ``speed``, ``budget``, ``fixed``, the ``allowed`` (q, n) vehicle/node mask and ``near``
(n, K) neighbour lists.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from llvmlite import ir
from numba import njit, objmode, types
from numba.core import cgutils
from numba.extending import intrinsic
from scipy.spatial import cKDTree

from ..problem import Problem, Routes

#: Slack on the budget inside compiled code; well below ``problem.FEASIBILITY_TOLERANCE``.
BUDGET_SLACK = 1e-7
#: Smallest change in time or prize treated as an improvement.
IMPROVEMENT_EPS = 1e-9
#: Neighbours per node used by the swap and replace moves.
NEIGHBOURS = 20


def make_instance(problem: Problem, allowed: np.ndarray | None = None) -> tuple:
    """Arrays of ``problem`` for the compiled kernels; ``allowed[k, v]``: vehicle k may visit v."""
    n, q = problem.n, problem.q
    D = np.ascontiguousarray(problem.extended_dist, dtype=np.float64)  # one (n + 2q)^2 pass
    if allowed is None:
        allowed = np.ones((q, n), dtype=np.bool_)
    return (

        D,
        problem.prize.astype(np.float64),
        problem.service.astype(np.float64),
        problem.speed.astype(np.float64),
        problem.budget.astype(np.float64),
        problem.fixed_time.astype(np.float64),
        np.ascontiguousarray(allowed, dtype=np.bool_),
        nearest(problem.xy, min(NEIGHBOURS, max(n - 1, 0))),
    )


def nearest(xy: np.ndarray, k: int) -> np.ndarray:
    """(n, k) indices of each point's ``k`` nearest other points, by distance then index (a k-d
    tree query, not a sort of the (n, n) matrix: 10,000 sensors give 3,000+ nodes)."""
    n = len(xy)
    if k == 0:
        return np.zeros((n, 0), dtype=np.int64)
    dist, idx = cKDTree(xy).query(xy, k=k + 1)
    own = idx == np.arange(n)[:, None]
    own[~own.any(axis=1), -1] = True  # a row whose own point was crowded out by coincident ones
    dist, idx = dist[~own].reshape(n, k), idx[~own].reshape(n, k)
    order = np.lexsort((idx, dist), axis=1)
    return np.ascontiguousarray(np.take_along_axis(idx, order, 1), dtype=np.int64)


#: ``CLOCK_MONOTONIC`` of Linux, the clock behind ``time.perf_counter()`` there.
CLOCK_MONOTONIC = 1


@intrinsic
def _monotonic(typingctx):
    """Seconds of ``clock_gettime(CLOCK_MONOTONIC)``, converted as ``time.perf_counter()`` does."""
    def codegen(context, builder, signature, args):
        i32, i64, f64 = ir.IntType(32), ir.IntType(64), ir.DoubleType()
        timespec = ir.ArrayType(i64, 2)  # tv_sec, tv_nsec
        ts = cgutils.alloca_once(builder, timespec)
        clock = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]),
                                               "clock_gettime")
        builder.call(clock, [ir.Constant(i32, CLOCK_MONOTONIC), ts])
        sec, nsec = (builder.load(builder.gep(ts, [ir.Constant(i32, 0), ir.Constant(i32, i)])) for i in (0, 1))
        ns = builder.add(builder.mul(sec, ir.Constant(i64, 10**9)), nsec)
        return builder.fdiv(builder.sitofp(ns, f64), ir.Constant(f64, 1e9))
    return types.float64(), codegen


if sys.platform.startswith("linux"):
    @njit(cache=True)
    def now():
        """``time.perf_counter()`` from compiled code, for deadlines: the same clock read natively
        (a call back into Python for it costs some twenty times as much)."""
        return _monotonic()
else:
    @njit(cache=True)
    def now():
        """``time.perf_counter()`` from compiled code, for deadlines."""
        with objmode(t="float64"):
            t = time.perf_counter()
        return t


@njit(cache=True)
def route_time(inst, state, k):
    """Duration of route ``k``: fixed time + distance / speed + service."""
    D, prize, service, speed, budget, fixed, allowed, near = inst
    rt, rl, dur, where, pos = state
    dist = 0.0
    serv = 0.0
    for p in range(rl[k] + 1):
        dist += D[rt[k, p], rt[k, p + 1]]
    for p in range(1, rl[k] + 1):
        serv += service[rt[k, p]]
    return fixed[k] + dist / speed[k] + serv


@njit(cache=True)
def refresh(inst, state, k):
    """Recompute duration and node positions of route ``k`` after it changed."""
    rt, rl, dur, where, pos = state
    for p in range(1, rl[k] + 1):
        v = rt[k, p]
        where[v] = k
        pos[v] = p
    dur[k] = route_time(inst, state, k)


@njit(cache=True)
def empty_state(n, q, inst):
    """A plan where every vehicle flies straight from its start to its end."""
    rt = np.zeros((q, n + 2), dtype=np.int64)
    for k in range(q):
        rt[k, 0] = n + k
        rt[k, 1] = n + q + k
    state = (rt, np.zeros(q, dtype=np.int64), np.zeros(q), np.full(n, -1, dtype=np.int64),
             np.zeros(n, dtype=np.int64))
    for k in range(q):
        refresh(inst, state, k)
    return state


@njit(cache=True)
def copy_state(state):
    rt, rl, dur, where, pos = state
    return (rt.copy(), rl.copy(), dur.copy(), where.copy(), pos.copy())


@njit(cache=True)
def assign_state(dst, src):
    """Copy ``src`` into ``dst`` in place."""
    dst[0][...] = src[0]
    dst[1][...] = src[1]
    dst[2][...] = src[2]
    dst[3][...] = src[3]
    dst[4][...] = src[4]


@njit(cache=True, inline="always")
def insertion_cost(inst, state, v, k, a, b):
    """Extra time of vehicle ``k`` for visiting ``v`` between extended nodes ``a`` and ``b``."""
    D, prize, service, speed, budget, fixed, allowed, near = inst
    return (D[a, v] + D[v, b] - D[a, b]) / speed[k] + service[v]


@njit(cache=True, inline="always")
def best_insertion(inst, state, v, k):
    """Cheapest extra time and position (insert after it) of ``v`` in route ``k``."""
    rt, rl, dur, where, pos = state
    best = np.inf
    best_p = 0
    for p in range(rl[k] + 1):
        c = insertion_cost(inst, state, v, k, rt[k, p], rt[k, p + 1])
        if c < best:
            best = c
            best_p = p
    return best, best_p


@njit(cache=True)
def insert_at(inst, state, v, k, p):
    """Visit ``v`` right after position ``p`` of route ``k``."""
    rt, rl, dur, where, pos = state
    L = rl[k]
    for s in range(L + 1, p, -1):
        rt[k, s + 1] = rt[k, s]
    rt[k, p + 1] = v
    rl[k] = L + 1
    refresh(inst, state, k)


@njit(cache=True)
def remove_at(inst, state, k, p):
    """Abandon the node at position ``p`` (1..L) of route ``k``; returns it."""
    rt, rl, dur, where, pos = state
    v = rt[k, p]
    L = rl[k]
    for s in range(p, L + 1):
        rt[k, s] = rt[k, s + 1]
    rl[k] = L - 1
    where[v] = -1
    refresh(inst, state, k)
    return v


@njit(cache=True, inline="always")
def fits(inst, state, k, extra):
    """Whether route ``k`` stays within budget after ``extra`` more time."""
    D, prize, service, speed, budget, fixed, allowed, near = inst
    return state[2][k] + extra <= budget[k] + BUDGET_SLACK


@njit(cache=True, inline="always")
def same_route(a, b, k):
    """Whether route ``k`` of plans ``a`` and ``b`` visits the same nodes in the same order."""
    L = a[1][k]
    return L == b[1][k] and (a[0][k, : L + 2] == b[0][k, : L + 2]).all()


@njit(cache=True)
def insert_unvisited(inst, state, bias, power, deadline):
    """Greedy recreate: repeatedly insert the abandoned node with the best
    ``prize * bias / extra time ** power`` ratio at its cheapest feasible position (``power`` < 1
    favours high prizes over cheap detours) until none fits or ``deadline`` (perf_counter)
    passes; returns the count. Every step keeps the plan feasible, so a cut run is too."""
    return recreate(inst, state, bias, power, deadline, state, False)[0]


@njit(cache=True)
def recreate(inst, state, bias, power, deadline, base, from_base):
    """:func:`insert_unvisited`; returns the count and whether the plan is then *full* (no
    abandoned node fits in any route). When ``from_base``, ``base`` is a full plan, so a node
    abandoned there fits in none of the routes both plans share, and its insertions into them
    are not computed until that route takes a node: the same insertions, fewer costs computed.

    Each abandoned node's cheapest insertion into each route is kept, and its ratio once it
    fits; after an insertion only the route that took it changes, and there a node's cheapest
    position is the best of its old one and the two new edges (see :func:`after_insertion`)."""
    D, prize, service, speed, budget, fixed, allowed, near = inst
    rt, rl, dur, where, pos = state
    q, n = allowed.shape
    free = np.flatnonzero((where < 0) & (prize > 0))  # candidates, ascending as they are tried
    m = len(free)
    cost = np.full((m, q), np.inf)
    at = np.zeros((m, q), dtype=np.int64)
    score = np.full((m, q), np.nan)  # NaN: not computed since the cost last changed
    taken = np.zeros(m, dtype=np.bool_)
    shared = np.zeros(q, dtype=np.bool_)  # routes as in base: base's abandoned nodes fit in none
    if from_base:
        for k in range(q):
            shared[k] = same_route(state, base, k)
    unknown = np.zeros((m, q), dtype=np.bool_)  # known not to fit, cost not computed
    for i in range(m):
        v = free[i]
        for k in range(q):
            if not allowed[k, v]:
                continue
            if shared[k] and base[3][v] < 0:
                unknown[i, k] = True
            else:
                cost[i, k], at[i, k] = best_insertion(inst, state, v, k)
    count = 0
    while True:
        best = -1.0
        bi = -1
        bk = -1
        fitting = False
        for i in range(m):
            if taken[i]:
                continue
            for k in range(q):
                c = cost[i, k]
                if not (c < np.inf and fits(inst, state, k, c)):
                    continue
                fitting = True
                if np.isnan(score[i, k]):
                    score[i, k] = prize[free[i]] * bias[free[i]] / (c + 1e-6) ** power
                if score[i, k] > best:
                    best = score[i, k]
                    bi = i
                    bk = k
        if bi < 0:
            return count, not fitting
        p = at[bi, bk]
        insert_at(inst, state, free[bi], bk, p)
        taken[bi] = True
        count += 1
        if now() >= deadline:
            return count, False
        for i in range(m):
            v = free[i]
            if taken[i] or not allowed[bk, v]:
                continue
            if unknown[i, bk]:
                c, at[i, bk] = best_insertion(inst, state, v, bk)
                unknown[i, bk] = False
            else:
                c, at[i, bk] = after_insertion(inst, state, v, bk, p, cost[i, bk], at[i, bk])
            if c != cost[i, bk]:
                cost[i, bk], score[i, bk] = c, np.nan


@njit(cache=True, inline="always")
def after_insertion(inst, state, v, k, p, c, at):
    """:func:`best_insertion` of ``v`` into route ``k`` right after a node was inserted after its
    position ``p``, from ``(c, at)``, the result before: the same value and position (the first
    cheapest), from the two new edges unless ``at`` was the edge replaced."""
    if at == p:
        return best_insertion(inst, state, v, k)
    rt = state[0]
    u = rt[k, p + 1]
    left = insertion_cost(inst, state, v, k, rt[k, p], u)  # now position p
    right = insertion_cost(inst, state, v, k, u, rt[k, p + 2])  # now position p + 1
    if at < p:  # the old best comes first; every other old position costs at least as much
        if left < c:
            c, at = left, p
        if right < c:
            c, at = right, p + 1
        return c, at
    best, best_p = np.inf, 0  # the new edges come first, then the old best, now at + 1
    if left < best:
        best, best_p = left, p
    if right < best:
        best, best_p = right, p + 1
    if c < best:
        best, best_p = c, at + 1
    return best, best_p


@njit(cache=True)
def collected(inst, state):
    """(prize collected, total duration) of a plan: the memetic search's lexicographic objective."""
    D, prize, service, speed, budget, fixed, allowed, near = inst
    rt, rl, dur, where, pos = state
    total = 0.0
    for v in range(len(where)):
        if where[v] >= 0:
            total += prize[v]
    return total, dur.sum()


@njit(cache=True, inline="always")
def better(a_prize, a_time, b_prize, b_time):
    """Whether (prize a, time a) beats (prize b, time b): more prize, then less time."""
    if a_prize > b_prize + IMPROVEMENT_EPS:
        return True
    return a_prize >= b_prize - IMPROVEMENT_EPS and a_time < b_time - IMPROVEMENT_EPS


def state_from_routes(inst: tuple, routes: Routes) -> tuple:
    """A state holding ``routes`` (node ids are trusted; see ``repair`` for feasibility)."""
    n, q = len(inst[1]), len(inst[3])
    state = empty_state(n, q, inst)
    rt, rl = state[0], state[1]
    for k, route in enumerate(routes):
        rt[k, 1 : len(route) + 1] = route
        rt[k, len(route) + 1] = n + q + k
        rl[k] = len(route)
        refresh(inst, state, k)
    return state


def routes_of(state: tuple) -> Routes:
    """Plain routes (lists of visit node ids) of a state."""
    rt, rl = state[0], state[1]
    return [[int(v) for v in rt[k, 1 : rl[k] + 1]] for k in range(len(rl))]


@njit(cache=True)
def drop_least_priority(inst, state, k):
    """Section 3 decoding rule: drop the least-priority node of route ``k`` (ties: the one saving
    the most time) until the route fits its budget."""
    D, prize, service, speed, budget, fixed, allowed, near = inst
    rt, rl, dur, where, pos = state
    while rl[k] > 0 and not fits(inst, state, k, 0.0):
        best_p = 1
        for p in range(2, rl[k] + 1):
            v, w = rt[k, p], rt[k, best_p]
            if prize[v] < prize[w] or (
                prize[v] == prize[w]
                and insertion_cost(inst, state, v, k, rt[k, p - 1], rt[k, p + 1])
                > insertion_cost(inst, state, w, k, rt[k, best_p - 1], rt[k, best_p + 1])
            ):
                best_p = p
        remove_at(inst, state, k, best_p)
