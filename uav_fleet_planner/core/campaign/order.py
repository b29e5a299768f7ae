"""Reading order within a sortie: buffers about to overflow are read first.

The orienteering search chooses each route's collection points and orders them for the
shortest flight; it does not see time. A sensor with level ``L``, rate ``r`` and capacity ``B``
that is read ``x`` seconds after the launch has lost ``r * max(0, x - tau)`` bytes by then, with
``tau = (B - L) / r``; the read empties the buffer, which then overflows after ``F = B / r``,
so if the next read comes ``T`` seconds after the launch the same sensor loses
``r * max(0, T - x - F)`` more by then: reading early saves the first term, reading late the
second; the order of a route weighs both. A sensor whose battery runs out at ``d`` strands what
it produces after its read, ``r * (d - x)``, and loses its whole buffer if read after ``d``.
:func:`order_for_overflow` moves stops within a route (relocations, reversal) and between
routes, so an idle UAV takes over stops that another would reach too late, while that lowers
the summed loss and every route stays within its budget, drops a stop whose prize is worth less
than what it delays and takes in one whose prize is worth more; flight time breaks ties. In
the first sortie, where buffers are full at the launch, a stop that overflows within the sortie
also moves where a route at its battery limit has room for it only without another stop: the
one of least prize leaves, when what that saves outweighs its prize (an urgent buffer read
early in place of one that can wait). With
``aged`` each read also earns its sensor's weight per second it comes before the longest
budget's end, so old data is read early, and a node without prize taken in, where that loses
no bytes. Then it fills the battery the sortie leaves idle. The score of a route is a compiled
kernel (numba), as the search's are.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numba import njit

from ..problem import Problem, Routes

#: Loss in bytes worth one second of flight when comparing two orders (a tie-break).
SECOND_BYTES = 1e-3


def overflow_onset(levels: np.ndarray, rates: np.ndarray, capacity: np.ndarray) -> np.ndarray:
    """Seconds after the launch at which each buffer starts to overflow (inf: never)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rates > 0, (capacity - levels) / rates, np.inf)


def order_for_overflow(problem: Problem, routes: Routes, node_of: np.ndarray, onset: np.ndarray,
                       rates: np.ndarray, late: np.ndarray | None = None, death: np.ndarray | None = None,
                       held: np.ndarray | None = None, prizes: np.ndarray | None = None,
                       spare: Sequence[int] = (), passes: int = 6, aged: np.ndarray | None = None,
                       evict: bool = False) -> Routes:
    """``routes`` reordered, and stops moved between routes, to lose fewer bytes; sensor ``s``
    sits at node ``node_of[s]`` and starts overflowing ``onset[s]`` s after the launch, at
    ``rates[s]`` bytes/s; a read before ``late[s]`` lets it overflow again before its next read
    (-inf: never); it dies at ``death[s]`` before its next read (inf: not) holding ``held[s]``
    bytes, and what it produces between its read and its death is stranded. Times relative to its
    stop's arrival, its own hello included. With ``prizes`` (bytes, per node) a stop is also
    dropped when what it delays loses more than its prize, and a node off the routes taken in
    where its prize outweighs what it adds. Last, the nodes ``spare`` (in that order) are
    inserted where they add no loss and keep every route within its budget and the longest
    route's duration (the battery left idle, without delaying the sortie's landing). ``aged[s]``
    (bytes per second) rewards an early read of sensor ``s`` (see module). With ``evict`` (and
    ``prizes``) a stop that overflows within the sortie also moves onto a full route in place of
    the stop of least prize (see module)."""
    routes = [list(r) for r in routes]
    order = np.argsort(node_of, kind="stable")
    node_of, onset, rates = node_of[order], np.asarray(onset, dtype=float)[order], np.asarray(rates, dtype=float)[order]
    late, death, held, aged = (np.full(len(order), fill) if a is None else np.asarray(a, dtype=float)[order]
                               for a, fill in ((late, -np.inf), (death, np.inf), (held, 0.0), (aged, 0.0)))
    horizon = float(problem.budget.max(initial=0.0))
    first = np.searchsorted(node_of, np.arange(problem.n + 1)).astype(np.int64)
    dist, dist_start, dist_end, direct = problem.dist, problem.dist_start, problem.dist_end, problem.dist_start_end

    def score(k: int, route: list[int]) -> float:
        return float(_score(np.asarray(route, dtype=np.int64), dist, dist_start[k], dist_end[k], float(direct[k]),
                            float(problem.speed[k]), float(problem.fixed_time[k]), problem.service, first, onset,
                            rates, late, death, held, aged, horizon))

    def fits(k: int, route: list[int]) -> bool:
        return problem.route_duration(k, route) <= problem.budget[k]

    scores = [score(k, r) for k, r in enumerate(routes)]
    urgent = set(node_of[onset < horizon].tolist())  # a sensor on it overflows within the sortie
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
        if prizes is not None and evict:
            improved = _move_evicting(routes, scores, urgent, prizes, score, problem) or improved
        for k in range(len(routes) if prizes is not None else 0):
            for i in range(len(routes[k]) - 1, -1, -1):
                rest = routes[k][:i] + routes[k][i + 1:]
                s = score(k, rest)
                if s + prizes[routes[k][i]] < scores[k] - 1e-9:
                    routes[k], scores[k], improved = rest, s, True
        visited = {v for r in routes for v in r}
        room = [problem.budget[k] - problem.route_duration(k, r) for k, r in enumerate(routes)]
        for v in (sorted(set(range(problem.n)) - visited, key=lambda v: -prizes[v]) if prizes is not None else []):
            best = None
            for k, route in enumerate(routes):
                if problem.service[v] > room[k]:  # no insertion fits: a detour is never shorter than nothing
                    continue
                for j in range(len(route) + 1):
                    moved = route[:j] + [v] + route[j:]
                    gain = prizes[v] - (score(k, moved) - scores[k])
                    if gain > 1e-9 and (best is None or gain > best[0]) and fits(k, moved):
                        best = (gain, k, moved)
            if best is not None:
                routes[best[1]], scores[best[1]], improved = best[2], score(best[1], best[2]), True
                room[best[1]] = problem.budget[best[1]] - problem.route_duration(best[1], best[2])
        if not improved:
            break
    landing = max((problem.route_duration(k, r) for k, r in enumerate(routes)), default=0.0)
    for v in (v for v in spare if all(v not in r for r in routes)):
        best = None
        for k, route in enumerate(routes):
            for j in range(len(route) + 1):
                moved = route[:j] + [v] + route[j:]
                duration = problem.route_duration(k, moved)
                extra = score(k, moved) - scores[k] - (duration - problem.route_duration(k, route)) * SECOND_BYTES
                fits_idle = duration <= min(problem.budget[k], landing)
                if extra <= 1e-9 and fits_idle and (best is None or duration < best[0]):
                    best = (duration, k, moved)
        if best is not None:
            routes[best[1]], scores[best[1]] = best[2], score(best[1], best[2])
    return routes


def _move_evicting(routes: list[list[int]], scores: list[float], urgent: set[int], prizes: np.ndarray,
                   score, problem: Problem) -> bool:
    """Each stop of ``urgent`` moved to the place (in any route) where it loses least, when that
    place fits only without another stop: the stop of least prize whose removal makes it fit
    leaves the routes; kept when the loss plus that prize falls. True if any stop moved."""
    changed = False
    for v in sorted(urgent):
        a = next((k for k, r in enumerate(routes) if v in r), None)
        if a is None:
            continue
        rest = [w for w in routes[a] if w != v]
        s_rest = score(a, rest)
        best = None
        for b in range(len(routes)):
            base = rest if b == a else routes[b]
            before = scores[a] if b == a else scores[a] + scores[b]
            for j in range(len(base) + 1):
                moved = base[:j] + [v] + base[j:]
                over = problem.route_duration(b, moved) - problem.budget[b]
                if over <= 0:
                    continue
                cost = np.where((_removal_saving(problem, b, moved) >= over) & (np.asarray(moved) != v),
                                prizes[moved], np.inf)
                i = int(np.argmin(cost))
                if cost[i] < before:
                    trial = moved[:i] + moved[i + 1:]
                    after = score(b, trial) + (0.0 if b == a else s_rest)
                    gain = before - after - cost[i]
                    if gain > 1e-9 and (best is None or gain > best[0]):
                        best = (gain, b, trial, after)
        if best is not None:
            _, b, trial, after = best
            if b != a:
                routes[a], scores[a] = rest, s_rest
            routes[b], scores[b] = trial, after - (0.0 if b == a else s_rest)
            changed = True
    return changed


def _removal_saving(problem: Problem, k: int, route: list[int]) -> np.ndarray:
    """(len(route),) the time UAV ``k`` saves on ``route`` without each of its stops."""
    r = np.asarray(route, dtype=int)
    into = np.concatenate(([problem.dist_start[k][r[0]]], problem.dist[r[:-1], r[1:]]))
    out = np.concatenate((problem.dist[r[:-1], r[1:]], [problem.dist_end[k][r[-1]]]))
    ends = np.concatenate(([problem.dist_start[k][r[1]] if len(r) > 1 else problem.dist_start_end[k]],
                           problem.dist[r[:-2], r[2:]],
                           [problem.dist_end[k][r[-2]]] if len(r) > 1 else []))
    return problem.service[r] + (into + out - ends) / problem.speed[k]


def _reorderings(route: Sequence[int]):
    yield list(reversed(route))
    for i in range(len(route)):
        rest = list(route[:i]) + list(route[i + 1:])
        for j in range(len(route)):
            if j != i:
                yield rest[:j] + [route[i]] + rest[j:]


@njit(cache=True)
def _score(route, dist, dist_start, dist_end, direct, speed, fixed, service, first, onset, rates, late, death,
           held, aged, horizon):  # pragma: no cover
    """Bytes the sensors of ``route`` lose (before their reads, after them until their next read
    or their death, or all they hold when read after their death), less each read's ``aged``
    reward until ``horizon``, plus the route's duration at :data:`SECOND_BYTES`."""
    if len(route) == 0:
        return (fixed + direct / speed) * SECOND_BYTES
    t = fixed / 2
    loss = 0.0
    for j in range(len(route)):
        v = route[j]
        t += (dist_start[v] if j == 0 else dist[route[j - 1], v]) / speed
        for s in range(first[v], first[v + 1]):
            if t >= death[s]:  # read too late: the sensor is dead and its buffer lost
                loss += held[s]
            else:
                after = death[s] - t if death[s] < np.inf else max(late[s] - t, 0.0)  # stranded, or overflow
                loss += rates[s] * (max(t - onset[s], 0.0) + after)
            loss -= aged[s] * max(horizon - t, 0.0)
        t += service[v]
    duration = t + dist_end[route[-1]] / speed + fixed / 2
    return loss + duration * SECOND_BYTES
