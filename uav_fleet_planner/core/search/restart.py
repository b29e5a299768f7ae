"""Restart walk: short independent runs inside one search, to feed the route pool.

The population and the elite walks of :func:`~.de.memetic_de` all descend from the same first
plans and, on some instances, settle in the same basin whatever the generation count; a run
with another seed often ends in a different one. The restart walk is such a run within the
search: an ILS walk from a fresh random greedy plan, continued every generation and started
again from a new one every :data:`RESTART_GENERATIONS` generations. Its routes go to the route
pool, so the set-packing MILP (:mod:`route_pool`) can join a route of another basin with the
best plan's routes; the best plan of each finished run joins the population, where route
exchange (:mod:`crossover`) mixes it with the others; and a run's best replaces the search's
best when it beats it.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from . import evaluate as ev
from .local_search import local_search

#: Generations one restart walk lasts before it starts again from a new random plan.
RESTART_GENERATIONS = 10

#: ``walk(current, best, stale)``: ILS steps on ``current``, updating ``best`` and ``stale``.
Walk = Callable[[tuple, tuple, np.ndarray], None]


class RestartWalk:
    """The walk's current plan, its best plan and its steps since that best improved."""

    def __init__(self, inst: tuple):
        self.inst = inst
        self.current: tuple | None = None
        self.best: tuple | None = None
        self.stale = np.zeros(1, dtype=np.int64)

    def step(self, t: int, walk: Walk, rng: np.random.Generator, deadline: float) -> tuple | None:
        """Generation ``t``'s steps, from a new random plan when ``t`` starts a period; returns
        the best plan of the run that period ended (``None`` in other generations)."""
        finished = None
        if self.current is None or (t - 1) % RESTART_GENERATIONS == 0:
            finished = self.best
            n, q = len(self.inst[1]), len(self.inst[3])
            self.current = ev.empty_state(n, q, self.inst)
            ev.insert_unvisited(self.inst, self.current, 0.5 + rng.random(n), 1.0, deadline)
            local_search(self.inst, self.current, deadline)
            self.best = ev.copy_state(self.current)
            self.stale[0] = 0
        walk(self.current, self.best, self.stale)
        return finished
