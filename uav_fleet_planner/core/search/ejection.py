"""Ejection chains across routes: a neighbourhood the local search and the ruin & recreate miss.

An abandoned node ``u`` goes into route ``A``, which then is over budget; a node ``w1`` of ``A``
leaves it so that it fits again, and goes into another route ``B``; if ``B`` is over budget in
turn, a node ``w2`` leaves it for a third route ``C``, which may eject a ``w3`` (up to
:data:`DEPTH` routes). The chain ends when a route takes its node without ejecting one, or the
last ejected node is abandoned; it gains ``prize(u)`` or ``prize(u) - prize(last ejected)``,
and is taken when that gain is positive (or zero and the plan is shorter). Every route of a
chain is a different one and changes by one node in and at most one out, each at its cheapest
position, so one table of cheapest insertions into the plan's routes prices every chain.

Where a local optimum keeps a node out only because its route is full of nodes that would fit
elsewhere only at a longer detour, no single move (relocate, swap, replace) gains, and a ruin
that frees the room rarely rebuilds the exact chain; the chain finds it. It draws no random
numbers.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .evaluate import BUDGET_SLACK, best_insertion, better, insert_at, now, remove_at
from .local_search import cheapest_three, removal_gain

#: Most routes one chain changes.
DEPTH = 3


@njit(cache=True)
def insertion_tables(inst, state):
    """(n, q, 3) cheapest travel-time insertions of every node into every route it may join and
    does not fly in (:func:`~.local_search.cheapest_three`), with their positions; and (n, q)
    whether route ``k`` visits one of node ``v``'s neighbours, the routes a chain tries for
    ``v``."""
    allowed, near = inst[6], inst[7]
    where = state[3]
    q, n = allowed.shape
    cost = np.full((n, q, 3), np.inf)
    at = np.full((n, q, 3), -1, dtype=np.int64)
    close = np.zeros((n, q), dtype=np.bool_)
    for v in range(n):
        for w in near[v]:
            if where[w] >= 0:
                close[v, where[w]] = True
        for k in range(q):
            if allowed[k, v] and where[v] != k:
                cheapest_three(inst, state, v, k, cost[v, k], at[v, k])
    return cost, at, close


@njit(cache=True, inline="always")
def duration_with(inst, state, cost, at, x, k, w):
    """Duration of route ``k`` with node ``x`` in at its cheapest position and node ``w`` of the
    route out (``w`` = -1: none out)."""
    D, service, speed = inst[0], inst[2], inst[3]
    rt, dur, pos = state[0], state[2], state[4]
    if w < 0:
        return dur[k] + cost[x, k, 0] + service[x]
    pw = pos[w]
    a, b = rt[k, pw - 1], rt[k, pw + 1]
    ins = (D[a, x] + D[x, b] - D[a, b]) / speed[k]
    for i in range(3):
        if at[x, k, i] >= 0 and at[x, k, i] != pw - 1 and at[x, k, i] != pw:
            ins = min(ins, cost[x, k, i])
            break
    return dur[k] - removal_gain(inst, state, w) + ins + service[x]


@njit(cache=True, inline="always")
def joins(inst, state, chain, d, x, k):
    """Whether level ``d`` of a chain may take node ``x`` into route ``k``: allowed, another route
    than ``x``'s and than the chain's earlier ones."""
    if k < 0 or not inst[6][k, x] or state[3][x] == k:
        return False
    for e in range(d):
        if chain[0, e] == k:
            return False
    return True


@njit(cache=True)
def best_chain(inst, state, deadline):
    """The best improving chain of ``state``: (prize gained, time changed, its length, its
    routes, the node each takes in and the node each ejects, -1 for none); length 0 when none
    improves. Level ``d`` takes its node ``x`` into a route near it without ejecting, or into the
    route of one of its :data:`~.evaluate.NEIGHBOURS` ejecting that neighbour."""
    prize, budget, near = inst[1], inst[4], inst[7]
    dur, where = state[2], state[3]
    q, n = inst[6].shape
    cost, at, close = insertion_tables(inst, state)
    best = np.full((3, DEPTH), -1, dtype=np.int64)
    best_gain, best_time, best_len = 0.0, 0.0, 0
    chain = np.full((3, DEPTH), -1, dtype=np.int64)  # the chain being priced: routes, in, out
    delta = np.zeros(DEPTH + 1)  # time changed by its first levels
    tried = np.zeros(DEPTH, dtype=np.int64)  # level d's candidates tried: routes, then neighbours
    for u in range(n):
        if where[u] >= 0 or prize[u] <= 0:
            continue
        if now() >= deadline:
            break
        d, chain[1, 0], tried[0] = 0, u, 0
        while d >= 0:
            x, j = chain[1, d], tried[d]
            if j >= q + near.shape[1]:
                d -= 1
                continue
            tried[d] += 1
            if j < q:
                k, w = j, -1
                if not close[x, k]:
                    continue
            else:
                w = near[x, j - q]
                k = where[w]
            if not joins(inst, state, chain, d, x, k):
                continue
            t = duration_with(inst, state, cost, at, x, k, w)
            if t > budget[k] + BUDGET_SLACK:
                continue
            chain[0, d], chain[2, d] = k, w
            delta[d + 1] = delta[d] + t - dur[k]
            gain = prize[u] - (prize[w] if w >= 0 else 0.0)  # w abandoned, or none out
            if better(gain, delta[d + 1], best_gain, best_time):
                best_gain, best_time, best_len = gain, delta[d + 1], d + 1
                best[:] = chain
            if w >= 0 and d + 1 < DEPTH:  # or w goes on to another route
                d += 1
                chain[1, d], tried[d] = w, 0
    return best_gain, best_time, best_len, best[0], best[1], best[2]


@njit(cache=True)
def ejection_chains(inst, state, deadline):
    """Apply the best improving chain of :func:`best_chain` while there is one (or until
    ``deadline``); returns how many were applied. The plan stays feasible throughout."""
    pos = state[4]
    applied = 0
    while now() < deadline:
        gain, dt, length, routes, took, ejected = best_chain(inst, state, deadline)
        if length == 0:
            return applied
        for d in range(length):
            k = routes[d]
            if ejected[d] >= 0:
                remove_at(inst, state, k, pos[ejected[d]])
            c, p = best_insertion(inst, state, took[d], k)
            insert_at(inst, state, took[d], k, p)
        applied += 1
    return applied
