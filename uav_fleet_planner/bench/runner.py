"""The bench loop: every solver on every instance and seed, judged by :func:`check_routes`.

A solver is ``solve(problem, time_limit, seed) -> routes``. Each run is timed on the wall
clock, its routes are checked on the float data, and an infeasible result (or a solver error)
scores 0 with the reason in the row, so nothing infeasible is ever counted.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import statistics
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from ..core import table
from ..core.problem import Problem, Routes, check_routes
from ..core.scenario import Scenario
from .peers import solve_ortools, solve_pyvrp
from .top import TopInstance

Solver = Callable[[Problem, float, int], Routes]

#: Solvers the planner is measured against; summary ratios are taken against these.
PEERS = ("ortools", "pyvrp")
#: Environment variables that pin numeric libraries to one thread. NUMBA_NUM_THREADS is left
#: alone: changing it after numba has started its pool fails; numba.set_num_threads is used.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@dataclass(frozen=True, eq=False)
class Instance:
    """A problem to bench; ``seeds`` restricts the solver seeds run on it (``None``: all)."""

    name: str
    suite: str  # "default" or "top"
    group: str  # summary group: the TOP set ("p4") or "default"
    problem: Problem
    best_known: float | None = None
    sensors: np.ndarray | None = None  # (n,) sensors read at each visit node
    seeds: tuple[int, ...] | None = None

    @classmethod
    def from_top(cls, top: TopInstance) -> Instance:
        """A Chao TOP instance, grouped by its set."""
        return cls(top.name, "top", f"p{top.set_id}", top.problem, top.best_known)

    @classmethod
    def from_scenario(cls, scenario: Scenario, name: str, suite: str, group: str, seed: int) -> Instance:
        """The routing problem of ``scenario``'s collection points (clustered with ``seed``), solved
        with that seed only."""
        from ..core.collection_points import collection_points  # sklearn: seconds to import
        from ..core.pipeline import build_problem

        cps = collection_points(scenario, seed=seed)
        return cls(name, suite, group, build_problem(scenario, cps),
                   sensors=np.asarray([len(cp.sensor_ids) for cp in cps]), seeds=(seed,))


@dataclass(frozen=True)
class Row:
    """The result of one (instance, solver, seed) run."""

    instance: str
    suite: str
    group: str
    solver: str
    seed: int
    score: float
    visited: int
    sensors: int | None
    gap: float | None
    wall_time: float
    feasible: bool
    reason: str = ""
    budget: float = 0.0  # the run's time limit (s)

    @property
    def key(self) -> tuple[str, str, int, float]:
        """What identifies a run in a results file: instance, solver, seed, budget."""
        return self.instance, self.solver, self.seed, self.budget


@dataclass(frozen=True)
class SolverSummary:
    """Per-solver aggregates over the rows of one bench."""

    solver: str
    runs: int
    infeasible: int
    default_median: float | None  # median collected priority on the default suite
    top_gap: dict[str, float] = field(default_factory=dict)  # TOP set -> mean gap
    ratios: dict[str, float] = field(default_factory=dict)  # "suite/peer" -> score ratio


def gap(score: float, best_known: float | None) -> float | None:
    """Relative gap ``(bks - score) / bks`` to the best-known score; 0 when ``bks`` is 0."""
    if best_known is None:
        return None
    return 0.0 if best_known == 0 else (best_known - score) / best_known


def planner_solver(algorithm: str, problem: Problem, time_limit: float, seed: int) -> Routes:
    """The project's planner with ``algorithm`` ("memetic" or "paper") in collaborative mode; the
    memetic one runs until the time limit (no generation cap), the paper's for its t_max."""
    from ..core.search import SearchSettings, solve

    generations = None if algorithm == "memetic" else SearchSettings.generations
    settings = SearchSettings(algorithm=algorithm, mode="collaborative", generations=generations, seed=seed,
                              time_limit=time_limit)
    return solve(problem, settings).routes


#: Every solver the bench knows, by its command-line name.
SOLVERS: dict[str, Solver] = {
    "memetic": partial(planner_solver, "memetic"),
    "paper": partial(planner_solver, "paper"),
    "ortools": solve_ortools,
    "pyvrp": solve_pyvrp,
}
_MODULES = {
    "memetic": "uav_fleet_planner.core.search",
    "paper": "uav_fleet_planner.core.search",
    "ortools": "ortools",
    "pyvrp": "pyvrp",
}


def available_solvers(names: Iterable[str]) -> tuple[dict[str, Solver], list[str]]:
    """The named solvers whose package is importable, and a message for each missing one."""
    solvers: dict[str, Solver] = {}
    messages: list[str] = []
    for name in names:
        if name not in SOLVERS:
            raise ValueError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}")
        if importlib.util.find_spec(_MODULES[name]) is not None:
            solvers[name] = SOLVERS[name]
        elif name in PEERS:
            messages.append(f"{name} is not installed (pip install .[bench]); skipping {name}")
        else:
            messages.append(f"{_MODULES[name]} is missing; skipping {name}")
    return solvers, messages


def single_thread() -> None:
    """Pin OpenMP, BLAS and numba to one thread for this process (and later imports)."""
    for var in THREAD_VARIABLES:
        os.environ[var] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    import numba

    numba.set_num_threads(1)


def warm_up(solvers: dict[str, Solver], time_limit: float = 0.2) -> None:
    """Run every solver once on a tiny problem, untimed, so JIT compilation and lazy imports
    are not charged to the first benchmarked run; errors surface in the benchmarked runs."""
    tiny = Problem(xy=[[1, 0], [1, 1], [0, 1]], prize=[1, 2, 3], service=[0.1, 0.1, 0.1],
                   start_xy=[[0, 0], [0, 0]], end_xy=[0, 0], speed=1.0, budget=3.0, name="warm-up")
    if {"memetic", "paper"} & set(solvers):
        from ..core.search import warm_up as load_kernels

        load_kernels()
    for solver in solvers.values():
        with contextlib.suppress(Exception):
            solver(tiny, time_limit, 0)


def run_one(instance: Instance, name: str, solver: Solver, seed: int, time_limit: float) -> Row:
    """Run one solver once and judge its routes with :func:`check_routes`."""
    problem = instance.problem
    t0 = time.perf_counter()
    try:
        routes = [list(map(int, r)) for r in solver(problem, time_limit, seed)]
        errors = check_routes(problem, routes)
    except Exception as e:  # a crashing solver is reported, not fatal for the bench
        routes, errors = [], [f"{type(e).__name__}: {e}"]
    wall = time.perf_counter() - t0
    feasible = not errors
    visited = sorted({i for r in routes for i in r}) if feasible else []
    score = problem.total_prize(routes) if feasible else 0.0
    sensors = None if instance.sensors is None else int(instance.sensors[visited].sum())
    return Row(
        instance.name, instance.suite, instance.group, name, seed, score, len(visited), sensors,
        gap(score, instance.best_known), wall, feasible, "; ".join(errors[:3]), time_limit,
    )


def run_bench(
    instances: Sequence[Instance],
    solvers: dict[str, Solver],
    seeds: Sequence[int],
    time_limit: float,
    on_row: Callable[[Row], None] = lambda row: None,
    done: Sequence[Row] = (),
) -> list[Row]:
    """Every solver on every instance and seed, one after the other; ``on_row`` sees each new
    row. A run whose :attr:`Row.key` is in ``done`` (a resumed results file) is not run again:
    its row is reused."""
    previous = {r.key: r for r in done}
    rows = []
    for instance in instances:
        for seed in seeds if instance.seeds is None else instance.seeds:
            for name, solver in solvers.items():
                key = (instance.name, name, seed, time_limit)
                if key in previous:
                    rows.append(previous[key])
                    continue
                rows.append(run_one(instance, name, solver, seed, time_limit))
                on_row(rows[-1])
    return rows


def read_results(path: str) -> list[Row]:
    """The rows of a results file written by :func:`append_result` (none when it is missing)."""
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [Row(**json.loads(line)) for line in f if line.strip()]


def append_result(path: str, row: Row) -> None:
    """Append ``row`` to the results file (JSON lines), flushed so an interrupted bench resumes."""
    with open(path, "a") as f:
        f.write(json.dumps(asdict(row)) + "\n")


def summarize(rows: Sequence[Row]) -> list[SolverSummary]:
    """Median priority on the default suite, mean gap per TOP set, score ratios to the peers.

    The ratio against a peer is the summed score over the (instance, seed) runs both
    solvers made in a suite, divided by the peer's summed score there.
    """
    score = {(r.solver, r.instance, r.seed): r.score for r in rows}
    out = []
    for solver in dict.fromkeys(r.solver for r in rows):
        mine = [r for r in rows if r.solver == solver]
        default = [r.score for r in mine if r.suite == "default"]
        gaps: dict[str, list[float]] = {}
        for r in mine:
            if r.gap is not None:
                gaps.setdefault(r.group, []).append(r.gap)
        ratios = {}
        for peer in PEERS:
            for suite in dict.fromkeys(r.suite for r in mine):
                pairs = [
                    (r.score, score[peer, r.instance, r.seed])
                    for r in mine
                    if r.suite == suite and (peer, r.instance, r.seed) in score
                ]
                peer_total = sum(p for _, p in pairs)
                if peer != solver and peer_total > 0:
                    ratios[f"{suite}/{peer}"] = sum(s for s, _ in pairs) / peer_total
        out.append(SolverSummary(
            solver, len(mine), sum(not r.feasible for r in mine),
            statistics.median(default) if default else None,
            {g: float(np.mean(v)) for g, v in sorted(gaps.items())},
            ratios,
        ))
    return out


ROW_HEADER = ("instance", "solver", "seed", "score", "visited", "gap", "time_s", "feasible")


def row_cells(row: Row) -> tuple[str, ...]:
    """The printed cells of a row; ``visited`` is nodes, or nodes/sensors on the default suite."""
    visited = f"{row.visited}" if row.sensors is None else f"{row.visited}/{row.sensors}"
    return (
        row.instance,
        row.solver,
        str(row.seed),
        _number(row.score),
        visited,
        "-" if row.gap is None else f"{100 * row.gap:.2f}%",
        f"{row.wall_time:.2f}",
        "yes" if row.feasible else f"NO: {row.reason}",
    )


def summary_table(summaries: Sequence[SolverSummary]) -> tuple[list[str], list[list[str]]]:
    """Header and cells of the summary: one line per solver."""
    groups = list(dict.fromkeys(g for s in summaries for g in s.top_gap))
    ratios = list(dict.fromkeys(k for s in summaries for k in s.ratios))
    default = any(s.default_median is not None for s in summaries)
    header = ["solver", "runs", "infeasible"] + ["median default"] * default
    header += [f"gap {g}" for g in groups] + [f"x {k}" for k in ratios]
    cells = []
    for s in summaries:
        line = [s.solver, str(s.runs), str(s.infeasible)]
        if default:
            line.append("-" if s.default_median is None else _number(s.default_median))
        line += [f"{100 * s.top_gap[g]:.2f}%" if g in s.top_gap else "-" for g in groups]
        line += [f"{s.ratios[k]:.3f}" if k in s.ratios else "-" for k in ratios]
        cells.append(line)
    return header, cells


#: Gaps above this are "hard" instances: the TOP report lists them with every solver beside.
HARD_GAP = 0.005


def top_set_table(rows: Sequence[Row]) -> tuple[list[str], list[list[str]]]:
    """Per TOP set and solver: instances, mean and max gap (over instances, each the mean over
    its seeds) and how many are above 0.5 % and 1.5 %."""
    header = ["set", "solver", "instances", "mean gap", "max gap", "> 0.5 %", "> 1.5 %"]
    cells = []
    per = instance_gaps(rows)
    for group in sorted({r.group for r in rows if r.gap is not None}):
        for solver in dict.fromkeys(r.solver for r in rows):
            gaps = [g for (gr, sv, _), g in per.items() if gr == group and sv == solver]
            if gaps:
                cells.append([group, solver, str(len(gaps)), f"{100 * np.mean(gaps):.2f}%",
                              f"{100 * max(gaps):.2f}%", str(sum(g > HARD_GAP for g in gaps)),
                              str(sum(g > 0.015 for g in gaps))])
    return header, cells


def instance_gaps(rows: Sequence[Row]) -> dict[tuple[str, str, str], float]:
    """(set, solver, instance) -> mean gap over the instance's seeds."""
    out: dict[tuple[str, str, str], list[float]] = {}
    for r in rows:
        if r.gap is not None:
            out.setdefault((r.group, r.solver, r.instance), []).append(r.gap)
    return {k: float(np.mean(v)) for k, v in out.items()}


def hard_instances(rows: Sequence[Row]) -> list[str]:
    """TOP instances where some solver's mean gap is above :data:`HARD_GAP`, in bench order."""
    return list(dict.fromkeys(inst for (_, _, inst), g in instance_gaps(rows).items() if g > HARD_GAP))


def hard_table(rows: Sequence[Row]) -> tuple[list[str], list[list[str]]]:
    """One line per hard instance, the mean gap of every solver that ran on it beside."""
    per = instance_gaps(rows)
    solvers = list(dict.fromkeys(r.solver for r in rows if r.gap is not None))
    group = {r.instance: r.group for r in rows}
    cells = [[inst] + [f"{100 * per[key]:.2f}%" if (key := (group[inst], s, inst)) in per else "-" for s in solvers]
             for inst in hard_instances(rows)]
    return ["instance", *solvers], cells


def anytime_table(rows: Sequence[Row], reference: str = "memetic") -> tuple[list[str], list[list[str]]]:
    """The anytime curve: per instance group and budget, each solver's median collected
    priority over the seeds and ``reference``'s ratio to every other solver."""
    solvers = list(dict.fromkeys(r.solver for r in rows))
    others = [s for s in solvers if s != reference]
    header = ["shape", "budget s", *[f"median {s}" for s in solvers], *[f"x {o}" for o in others]]
    cells = []
    for group in dict.fromkeys(r.group for r in rows):
        for budget in sorted({r.budget for r in rows if r.group == group}):
            med = {s: statistics.median(v) for s in solvers
                   if (v := [r.score for r in rows if (r.group, r.solver, r.budget) == (group, s, budget)])}
            line = [group, _number(budget), *[_number(med[s]) if s in med else "-" for s in solvers]]
            line += [f"{med[reference] / med[o]:.3f}" if reference in med and med.get(o) else "-" for o in others]
            cells.append(line)
    return header, cells


def _number(x: float) -> str:
    return f"{x:.0f}" if x == int(x) else f"{x:.2f}"


def write_csv(rows: Sequence[Row], path: str) -> None:
    """All rows, one per line, with every :class:`Row` field as a column."""
    fields = list(Row.__dataclass_fields__)
    Path(path).write_text(table.csv_text(fields, [[getattr(r, f) for f in fields] for r in rows]))


def write_markdown(rows: Sequence[Row], summaries: Sequence[SolverSummary], path: str) -> None:
    """The row table and the summary table as markdown."""
    text = "## Runs\n\n" + table.markdown(ROW_HEADER, [row_cells(r) for r in rows])
    text += "\n\n## Summary\n\n" + table.markdown(*summary_table(summaries)) + "\n"
    Path(path).write_text(text)
