"""The whole pipeline under a time limit: collection points, grouping, search and the plan.

Each run calls :func:`~uav_fleet_planner.core.pipeline.plan_mission` with ``time_limit`` and
records the wall time against the allowance ``limit + max(5 %, 0.2 s)``, the process's peak
resident memory after the run (runs go from small to large, so it is the peak of the largest
so far), and whether the plan passes :func:`~uav_fleet_planner.core.plan.check_plan`.
"""

from __future__ import annotations

import resource
import time
from dataclasses import dataclass
from typing import Callable, Sequence

from ..core.pipeline import PlannerSettings, plan_mission
from ..core.plan import Plan, check_plan
from ..core.replan import FleetState, UavState, replan, updated_scenario
from ..core.scenario import Scenario
from ..core.search.settings import SearchSettings


def allowance(limit: float) -> float:
    """The wall time a run with ``limit`` may take: the limit plus max(5 %, 0.2 s)."""
    return limit + max(0.05 * limit, 0.2)


@dataclass(frozen=True)
class PipelineRow:
    """One :func:`plan_mission` run under a time limit."""

    scenario: str
    sensors: int
    uavs: int
    limit: float
    wall_time: float
    peak_mb: float
    priority: float
    visited: int
    feasible: bool
    note: str

    @property
    def within(self) -> bool:
        """Whether the run returned within :func:`allowance`."""
        return self.wall_time <= allowance(self.limit)


def run_pipeline(scenario: Scenario, limit: float, seed: int) -> PipelineRow:
    """Plan ``scenario`` with the memetic planner under ``limit`` seconds, no generation cap."""
    settings = PlannerSettings(SearchSettings(generations=None, time_limit=limit, seed=seed))
    started = time.perf_counter()
    plan = plan_mission(scenario, settings)
    wall = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return PipelineRow(scenario.name, len(scenario.sensors), len(scenario.uavs), limit, wall, peak,
                       float(plan.metrics.get("collected_priority", 0.0)), len(plan.visited_sensors),
                       not check_plan(scenario, plan), plan.note)


def mid_mission(plan: Plan) -> FleetState:
    """The fleet half-way through ``plan``: every UAV at the middle stop of its route (its start
    when it has none) with half its budget left, the first UAV failed, nothing collected yet."""
    uavs = []
    for k, u in enumerate(plan.uavs):
        stop = u.stops[len(u.stops) // 2] if u.stops else None
        x, y = (stop.x, stop.y) if stop else (u.start_x, u.start_y)
        uavs.append(UavState(u.uav_id, x, y, u.budget_s / 2, alive=k > 0))
    return FleetState(uavs=uavs, time_s=1.0)


def run_replan(scenario: Scenario, limit: float, seed: int) -> PipelineRow:
    """A re-plan of ``scenario`` under ``limit`` after its first UAV failed mid-mission
    (:func:`mid_mission` of a plan made in 10 s or 20 generations)."""
    first = plan_mission(scenario, PlannerSettings(SearchSettings(generations=20, seed=seed, time_limit=10.0)))
    state = mid_mission(first)
    settings = PlannerSettings(SearchSettings(generations=None, time_limit=limit, seed=seed))
    started = time.perf_counter()
    plan = replan(scenario, first, state, settings)
    wall = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return PipelineRow(f"replan {scenario.name}", len(scenario.sensors), len(scenario.uavs), limit, wall, peak,
                       float(plan.metrics.get("collected_priority", 0.0)), len(plan.visited_sensors),
                       not check_plan(updated_scenario(scenario, state), plan), plan.note)


def run_pipelines(scenarios: Sequence[Scenario], limits: Sequence[float], seed: int,
                  on_row: Callable[[PipelineRow], None] = lambda row: None) -> list[PipelineRow]:
    """Every scenario at every limit, in the given order; ``on_row`` sees each row."""
    rows = []
    for scenario in scenarios:
        for limit in limits:
            rows.append(run_pipeline(scenario, limit, seed))
            on_row(rows[-1])
    return rows


PIPELINE_HEADER = ("scenario", "sensors", "uavs", "limit s", "wall s", "allowed s", "over s", "within",
                   "peak MB", "priority", "visited", "feasible", "note")


def pipeline_cells(row: PipelineRow) -> list[str]:
    """The printed cells of a pipeline row."""
    return [row.scenario, str(row.sensors), str(row.uavs), f"{row.limit:g}", f"{row.wall_time:.2f}",
            f"{allowance(row.limit):.2f}", f"{row.wall_time - allowance(row.limit):+.2f}", "yes" if row.within else "NO", f"{row.peak_mb:.0f}",
            f"{row.priority:.0f}", str(row.visited), "yes" if row.feasible else "NO", row.note]


def verdict(rows: Sequence[PipelineRow]) -> tuple[str, int]:
    """The summary line of ``rows`` and the bench's exit code: 1 when any run was over its
    :func:`allowance` or infeasible, else 0."""
    if not rows:
        return "no runs", 0
    late = [r for r in rows if not r.within]
    infeasible = sum(not r.feasible for r in rows)
    worst = max(rows, key=lambda r: r.wall_time - allowance(r.limit))
    text = (f"{len(rows) - len(late)} of {len(rows)} runs within limit + max(5 %, 0.2 s); closest to or past "
            f"its allowance: {worst.wall_time - allowance(worst.limit):+.2f} s ({worst.scenario}, limit "
            f"{worst.limit:g} s); {infeasible} infeasible")
    return text, int(bool(late) or bool(infeasible))
