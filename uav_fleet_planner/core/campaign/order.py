"""Reading order within a sortie: buffers about to overflow are read first.

The orienteering search chooses each route's collection points and orders them for the
shortest flight; it does not see time. A sensor with level ``L``, rate ``r`` and capacity ``B``
that is read ``x`` seconds after the launch has lost ``r * max(0, x - tau)`` bytes by then, with
``tau = (B - L) / r``; the read empties the buffer, so these are the losses the order of a
route decides within the sortie. :func:`order_for_overflow` moves
stops within a route (relocations, reversal) and between routes, so an idle UAV takes over
stops that another would reach too late, while that lowers the summed loss and every route
stays within its budget; flight time breaks ties.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..problem import Problem, Routes

#: Loss in bytes worth one second of flight when comparing two orders (a tie-break).
SECOND_BYTES = 1e-3


def overflow_onset(levels: np.ndarray, rates: np.ndarray, capacity: np.ndarray) -> np.ndarray:
    """Seconds after the launch at which each buffer starts to overflow (inf: never)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rates > 0, (capacity - levels) / rates, np.inf)


def order_for_overflow(problem: Problem, routes: Routes, node_of: np.ndarray, onset: np.ndarray,
                       rates: np.ndarray, passes: int = 6) -> Routes:
    """``routes`` reordered, and stops moved between routes, to lose fewer bytes before the
    reads; sensor ``s`` sits at node ``node_of[s]`` and starts overflowing ``onset[s]`` s after
    the launch (relative to its stop's arrival, its own upload included) at ``rates[s]`` bytes/s."""
    routes = [list(r) for r in routes]

    def score(k: int, route: list[int]) -> float:
        return _score(problem, k, route, node_of, onset, rates)

    def fits(k: int, route: list[int]) -> bool:
        return problem.route_duration(k, route) <= problem.budget[k]

    scores = [score(k, r) for k, r in enumerate(routes)]
    for _ in range(passes):
        improved = False
        for k in range(len(routes)):
            for candidate in _reorderings(routes[k]):
                s = score(k, candidate)
                if s < scores[k] - 1e-9 and fits(k, candidate):
                    routes[k], scores[k], improved = candidate, s, True
        for a in range(len(routes)):
            for i in range(len(routes[a]) - 1, -1, -1):
                rest = routes[a][:i] + routes[a][i + 1:]
                s_rest = score(a, rest)
                for b in range(len(routes)):
                    if b == a:
                        continue
                    for j in range(len(routes[b]) + 1):
                        moved = routes[b][:j] + [routes[a][i]] + routes[b][j:]
                        s = score(b, moved)
                        if s + s_rest < scores[a] + scores[b] - 1e-9 and fits(b, moved):
                            routes[a], routes[b], scores[a], scores[b], improved = rest, moved, s_rest, s, True
                            break
                    if routes[a] is rest:
                        break
        if not improved:
            break
    return routes


def _reorderings(route: Sequence[int]):
    yield list(reversed(route))
    for i in range(len(route)):
        rest = list(route[:i]) + list(route[i + 1:])
        for j in range(len(route)):
            if j != i:
                yield rest[:j] + [route[i]] + rest[j:]


def _score(problem: Problem, k: int, route: Sequence[int], node_of: np.ndarray, onset: np.ndarray,
           rates: np.ndarray) -> float:
    """Bytes lost before the reads of ``route`` plus its duration at :data:`SECOND_BYTES`."""
    if not route:
        return problem.route_duration(k, route) * SECOND_BYTES
    r = np.asarray(route, dtype=int)
    legs = np.concatenate([[problem.dist_start[k, r[0]]], problem.dist[r[:-1], r[1:]]]) / problem.speed[k]
    arrival = np.full(problem.n, np.nan)
    arrival[r] = problem.fixed_time[k] / 2 + np.cumsum(legs) + np.concatenate([[0.0], np.cumsum(problem.service[r])[:-1]])
    x = arrival[node_of]
    on = ~np.isnan(x)
    loss = float((rates[on] * np.maximum(x[on] - onset[on], 0.0)).sum())
    return loss + problem.route_duration(k, route) * SECOND_BYTES
