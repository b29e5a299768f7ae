"""Route-level recombination of two plans: a vehicle-indexed selective route exchange (SREX,
Nagata & Kobayashi 2010, as HGS-style solvers use it).

Every UAV has its own start, speed and budget, so a route can only move to the same vehicle:
the child takes the routes of a set ``S`` of vehicles from parent ``b`` (one vehicle and the
vehicles whose routes lie nearest to it in ``b``), keeps parent ``a``'s routes of the other
vehicles without the nodes ``b``'s routes of ``S`` already visit, and abandons the rest. The
caller recreates the abandoned nodes (:func:`~.evaluate.insert_unvisited`) and improves the
child (:func:`~.local_search.local_search`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .evaluate import copy_state, drop_least_priority, refresh


@njit(cache=True)
def neighbouring_routes(inst, state, k0, m):
    """Vehicle ``k0`` and the ``m - 1`` vehicles whose routes hold the most near-neighbours
    (``inst[7]``) of route ``k0``'s nodes, as a (q,) mask."""
    near = inst[7]
    rt, rl, where = state[0], state[1], state[3]
    q = len(rl)
    score = np.zeros(q)
    for p in range(1, rl[k0] + 1):
        for w in near[rt[k0, p]]:
            if where[w] >= 0:
                score[where[w]] += 1.0
    score[k0] = np.inf
    chosen = np.zeros(q, dtype=np.bool_)
    for k in np.argsort(-score, kind="mergesort")[:m]:
        chosen[k] = True
    return chosen


@njit(cache=True)
def route_exchange(inst, a, b, k0, m):
    """The child of ``a`` and ``b``: ``b``'s routes of :func:`neighbouring_routes` ``(b, k0, m)``,
    ``a``'s other routes without those routes' nodes; feasible when ``a`` and ``b`` are (removing
    nodes only shortens a route; any route still over budget drops its least-priority nodes)."""
    child = copy_state(a)
    rt, rl, where = child[0], child[1], child[3]
    b_rt, b_rl, b_where = b[0], b[1], b[3]
    q = len(rl)
    taken = neighbouring_routes(inst, b, k0, m)
    for k in range(q):
        if taken[k]:
            for p in range(1, rl[k] + 1):
                where[rt[k, p]] = -1
            rt[k, : b_rl[k] + 2] = b_rt[k, : b_rl[k] + 2]
            rl[k] = b_rl[k]
        else:
            out = 1
            for p in range(1, rl[k] + 2):  # the end node (p = rl + 1) is always kept
                v = rt[k, p]
                if p <= rl[k] and b_where[v] >= 0 and taken[b_where[v]]:
                    continue
                rt[k, out] = v
                out += 1
            rl[k] = out - 2
    for k in range(q):
        refresh(inst, child, k)
    for k in range(q):
        drop_least_priority(inst, child, k)
    return child
