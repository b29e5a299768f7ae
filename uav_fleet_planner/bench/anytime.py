"""The short-budget comparison: the memetic plan at a short limit against PyVRP at a longer one,
side by side in one run, and where the memetic planner's time went.

A *pair* ``(a, b)`` compares memetic at ``a`` seconds with PyVRP at ``b`` seconds on the same
instance and seed; the ratio is the median collected priority of memetic over PyVRP's (>= 1: the
memetic plan collects at least as much).
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from typing import Sequence

from ..core.problem import Problem, Routes
from ..core.search import SearchSettings, Stages, solve
from .runner import Row

#: (memetic seconds, PyVRP seconds) of the anytime1s suite.
PAIRS: tuple[tuple[float, float], ...] = ((1.0, 10.0), (0.5, 1.0))
#: What the ratio column means, printed under the table.
DIRECTION = "ratio = memetic median / pyvrp median of the collected priority; >= 1: memetic collects at least as much"


@dataclass
class StagedMemetic:
    """The memetic planner as a bench solver (collaborative, no generation cap) that keeps the
    stage seconds and the generations of every run, by (problem name, seed, limit)."""

    runs: dict[tuple[str, int, float], tuple[Stages, int]] = field(default_factory=dict)

    def __call__(self, problem: Problem, time_limit: float, seed: int) -> Routes:
        result = solve(problem, SearchSettings(mode="collaborative", generations=None, seed=seed,
                                               time_limit=time_limit))
        self.runs[problem.name, seed, time_limit] = (result.stages, result.generations)
        return result.routes


def _median(rows: list[Row], group: str, solver: str, budget: float) -> tuple[float | None, dict[int, float]]:
    by_seed = {r.seed: r.score for r in rows if (r.group, r.solver, r.budget) == (group, solver, budget)}
    return (statistics.median(by_seed.values()) if by_seed else None), by_seed


def pair_table(rows: list[Row], pairs: Sequence[tuple[float, float]] = PAIRS, solver: str = "memetic",
               peer: str = "pyvrp") -> tuple[list[str], list[list[str]]]:
    """Per shape and pair: both medians over the seeds, their ratio and the lowest per-seed ratio."""
    header = ["shape"]
    for a, b in pairs:
        header += [f"{solver} {a:g} s", f"{peer} {b:g} s", f"ratio {a:g}/{b:g}", "worst seed"]
    cells = []
    for group in dict.fromkeys(r.group for r in rows):
        line = [group]
        for a, b in pairs:
            mine, my_seeds = _median(rows, group, solver, a)
            theirs, their_seeds = _median(rows, group, peer, b)
            per_seed = [my_seeds[s] / their_seeds[s] for s in my_seeds if their_seeds.get(s)]
            line += ["-" if mine is None else f"{mine:.2f}", "-" if theirs is None else f"{theirs:.2f}",
                     f"{mine / theirs:.3f}" if mine is not None and theirs else "-",
                     f"{min(per_seed):.3f}" if per_seed else "-"]
        cells.append(line)
    return header, cells


def stage_table(memetic: StagedMemetic, group_of: dict[str, str],
                budget: float) -> tuple[list[str], list[list[str]]]:
    """Per shape (``group_of``: problem name -> shape): the mean seconds of each search stage over
    the memetic runs at ``budget``, and their mean generations."""
    runs: dict[str, list[tuple[Stages, int]]] = {}
    for (name, _, limit), run in memetic.runs.items():
        if limit == budget:
            runs.setdefault(group_of.get(name, name), []).append(run)
    stages = list(dict.fromkeys(s for rs in runs.values() for st, _ in rs for s in st.seconds))
    cells = [[group, *[f"{statistics.mean(st.seconds.get(s, 0.0) for st, _ in rs):.3f}" for s in stages],
              f"{statistics.mean(g for _, g in rs):.1f}"] for group, rs in runs.items()]
    return ["shape", *stages, "generations"], cells
