"""Restart walk: short independent runs inside one search, to feed the route pool.

The population and the elite walks of :func:`~.de.memetic_de` all descend from the same first
plans and, on some instances, settle in the same basin whatever the generation count; a run
with another seed often ends in a different one. The restart walk is such a run within the
search: an ILS walk from a fresh random greedy plan, continued in every generation in which the
tight elite walk stalls, and started again from a new one every :data:`RESTART_GENERATIONS` of
its generations. It draws from its own random stream and keeps its own ruin-operator weights,
so the rest of the search makes the same moves with it as without it. Its best routes go to
the route pool, so the set-packing MILP (:mod:`route_pool`) can join a route of another basin
with the best plan's routes, and a run's best replaces the search's best when it beats it.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from . import evaluate as ev
from .local_search import local_search, ruin_weights

#: Generations (of its own) one restart walk lasts before it starts again from a new random plan.
RESTART_GENERATIONS = 10

#: ``walk(current, best, stale, weights, seed)``: ILS steps on ``current``, updating ``best``,
#: ``stale`` and the ruin-operator ``weights``, drawing from ``seed``.
Walk = Callable[[tuple, tuple, np.ndarray, np.ndarray, int], None]


class RestartWalk:
    """The walk's current plan, its best plan, its steps since that best improved, the
    generations it has run, its ruin-operator weights and its random stream."""

    def __init__(self, inst: tuple, rng: np.random.Generator):
        self.inst = inst
        self.rng = rng
        self.weights = ruin_weights()
        self.current: tuple | None = None
        self.best: tuple | None = None
        self.stale = np.zeros(1, dtype=np.int64)
        self.generations = 0

    def step(self, walk: Walk, deadline: float) -> None:
        """One generation's steps, from a new random plan when it starts a period."""
        if self.generations % RESTART_GENERATIONS == 0:
            n, q = len(self.inst[1]), len(self.inst[3])
            self.current = ev.empty_state(n, q, self.inst)
            ev.insert_unvisited(self.inst, self.current, 0.5 + self.rng.random(n), 1.0, deadline)
            local_search(self.inst, self.current, deadline)
            self.best = ev.copy_state(self.current)
            self.stale[0] = 0
        self.generations += 1
        walk(self.current, self.best, self.stale, self.weights, int(self.rng.integers(2**31)))
