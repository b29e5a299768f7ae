"""Stopping criteria for the search, in the style of PyVRP: small callables ``stop(best_cost) -> bool``.

Each criterion is called once per generation with the best total cost found so far and says
whether the search should end. Combine several with :class:`FirstOf` (or ``a | b``).
"""

from __future__ import annotations

import time
from typing import Callable, Protocol


class StoppingCriterion(Protocol):
    """Anything that, given the best cost so far, says whether to stop."""

    def __call__(self, best_cost: float) -> bool: ...


class _Combinable:
    def __or__(self, other: StoppingCriterion) -> "FirstOf":
        return FirstOf(self, other)


class MaxIterations(_Combinable):
    """Stop after ``max_iterations`` calls (generations)."""

    def __init__(self, max_iterations: int) -> None:
        if max_iterations < 0:
            raise ValueError("max_iterations < 0 not understood.")
        self.max_iterations = max_iterations
        self._current = 0

    def __call__(self, best_cost: float) -> bool:
        self._current += 1
        return self._current > self.max_iterations


class MaxRuntime(_Combinable):
    """Stop once ``max_runtime`` seconds of ``clock`` (wall time by default) have passed since
    the first call."""

    def __init__(self, max_runtime: float, clock: Callable[[], float] = time.perf_counter) -> None:
        if max_runtime < 0:
            raise ValueError("max_runtime < 0 not understood.")
        self.max_runtime = max_runtime
        self.clock = clock
        self._start: float | None = None

    def __call__(self, best_cost: float) -> bool:
        if self._start is None:
            self._start = self.clock()
        return self.clock() - self._start > self.max_runtime


class NoImprovement(_Combinable):
    """Stop after ``max_iterations`` consecutive calls without a lower best cost."""

    def __init__(self, max_iterations: int) -> None:
        if max_iterations < 0:
            raise ValueError("max_iterations < 0 not understood.")
        self.max_iterations = max_iterations
        self._target = float("inf")
        self._counter = 0

    def __call__(self, best_cost: float) -> bool:
        if best_cost < self._target:
            self._target = best_cost
            self._counter = 0
        else:
            self._counter += 1
        return self._counter >= self.max_iterations


class FirstOf(_Combinable):
    """Stop as soon as any of the given criteria says so (all are called every time)."""

    def __init__(self, *criteria: StoppingCriterion) -> None:
        self.criteria = criteria

    def __call__(self, best_cost: float) -> bool:
        return any([criterion(best_cost) for criterion in self.criteria])
