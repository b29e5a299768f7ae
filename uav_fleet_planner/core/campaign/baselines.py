"""The two baselines a campaign is compared with.

- *myopic*: the paper's one-sortie planner re-run at every launch on the current priorities
  (the priority formula of the scenario format, fed by each sensor's state at the launch:
  overdue-ness, residual energy and buffer fill); its prizes are the sensors' ``rho``.
- *most-overdue-first*: collection points in decreasing order of their most overdue sensor
  (time since the last read over the read cycle), each inserted where it lengthens a route
  least, skipped when no route has the battery left for it. No search.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..problem import Problem, Routes
from ..scenario import Scenario


def myopic_prizes(sortie: Scenario) -> np.ndarray:
    """(n,) the priority ``rho`` of every sensor at the launch (0 for a dead one)."""
    return np.array([s.rho if s.alive else 0.0 for s in sortie.sensors])


def overdue(sortie: Scenario) -> np.ndarray:
    """(n,) time since the last read over the read cycle, per sensor (0 for a dead one)."""
    return np.array([s.last_read_s / s.read_cycle_s if s.alive else 0.0 for s in sortie.sensors])


def most_overdue_first(problem: Problem, urgency: Sequence[float]) -> Routes:
    """Routes built by cheapest feasible insertion of the nodes in decreasing ``urgency``."""
    routes: Routes = [[] for _ in range(problem.q)]
    duration = [problem.route_duration(k, []) for k in range(problem.q)]
    for v in sorted(range(problem.n), key=lambda i: (-urgency[i], i)):
        best = None
        for k, route in enumerate(routes):
            stops = [None] + route + [None]
            for pos in range(len(stops) - 1):
                a, b = stops[pos], stops[pos + 1]
                da = problem.dist_start[k, v] if a is None else problem.dist[a, v]
                db = problem.dist_end[k, v] if b is None else problem.dist[v, b]
                ab = (problem.dist_start_end[k] if b is None else problem.dist_start[k, b]) if a is None else (
                    problem.dist_end[k, a] if b is None else problem.dist[a, b])
                delta = (da + db - ab) / problem.speed[k] + problem.service[v]
                if duration[k] + delta <= problem.budget[k] and (best is None or delta < best[0]):
                    best = (delta, k, pos)
        if best is not None:
            delta, k, pos = best
            routes[k].insert(pos, v)
            duration[k] += delta
    return routes
