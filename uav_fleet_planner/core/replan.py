"""Re-planning during a mission: new routes for the live UAVs from where they are now.

A :class:`FleetState` says where each UAV is, how much battery it has left and whether it is
still flying, and which sensors have been collected, added or have died since. :func:`replan`
keeps the previous plan's collection points, on its routes and off them (:attr:`.plan.Plan.unvisited`),
minus what is collected or dead, and not its turn points: the new routes' detours are planned
afresh around the same zones; it clusters only the sensors none covers (newly added, or all the
abandoned ones of a plan read from a FleetPlan message), and searches again for the live
UAVs only, warm-started from their previous routes; dead UAVs get no route.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from .collection_points import CollectionPoint, collection_points
from .pipeline import (AIRSPACE_SHARE, CP_SHARE, PlannerSettings, groups_deadline, make_plan, permitted_points,
                       problem_within, search_within, sn_groups)
from .checks import check_ids, check_items, check_number, check_type, check_unique
from .plan import Plan
from .scenario import UINT32_MAX, Scenario, ScenarioError, Sensor
from .search import Stages


#: Share of a time limit by which a re-plan's SN-groups must be done (a first plan's:
#: :data:`.pipeline.GROUPS_SHARE`): the search starts from the previous routes as well, so the
#: time of more k-means starts (a quarter second at 5,000 sensors) goes to the search instead.
REPLAN_GROUPS_SHARE = 0.2


@dataclass(frozen=True)
class UavState:
    """One UAV now: position (local ENU m), battery left (s), alive, in the air or on the ground.

    Raises ValueError (``"field: why"``) when a field is of the wrong type or out of its range."""

    uav_id: str
    x: float
    y: float
    battery_s: float
    alive: bool = True
    airborne: bool = True

    def __post_init__(self) -> None:
        check_type("uav_id", self.uav_id, str)
        check_number("x", self.x)
        check_number("y", self.y)
        check_number("battery_s", self.battery_s, 0.0)
        check_type("alive", self.alive, bool)
        check_type("airborne", self.airborne, bool)


def battery_to_plan_with(battery_s: float, status_age_s: float, margin_s: float, airborne: bool) -> float:
    """The battery (s) a re-plan may spend for a UAV that reported ``battery_s`` ``status_age_s``
    ago: an airborne UAV flies on while the status ages and the new plan is made and sent, so
    that time and ``margin_s`` are held back; a UAV on the ground spends nothing meanwhile."""
    held_back = max(0.0, status_age_s) + margin_s if airborne else 0.0
    return max(0.0, battery_s - held_back)


@dataclass(frozen=True)
class FleetState:
    """The fleet and the network at mission time ``time_s``; UAVs not listed count as dead.

    Raises ValueError (``"field: why"``) when a field is of the wrong type or out of its range, or
    a UAV is listed twice (the sensors' ids and positions are the Scenario's to check)."""

    uavs: list[UavState]
    collected: list[int] = field(default_factory=list)  # sensor ids already read
    added: list[Sensor] = field(default_factory=list)  # sensors that joined the network
    died: list[int] = field(default_factory=list)  # sensor ids whose battery died
    time_s: float = 0.0

    def __post_init__(self) -> None:
        check_items("uavs", self.uavs, UavState)
        check_unique("uavs", [u.uav_id for u in self.uavs])
        check_ids("collected", self.collected, UINT32_MAX)
        check_items("added", self.added, Sensor)
        check_ids("died", self.died, UINT32_MAX)
        check_number("time_s", self.time_s, 0.0)


def updated_scenario(scenario: Scenario, state: FleetState) -> Scenario:
    """``scenario`` with the sensors of ``state.died`` dead and ``state.added`` appended
    (the Scenario checks their ids and positions)."""
    if not state.died and not state.added:
        return scenario  # nothing to check again (a scenario of 5,000 sensors takes 30 ms)
    known = {s.id for s in scenario.sensors}
    for i in state.died:
        if i not in known:
            raise ScenarioError(f"fleet state: died: unknown sensor id {i}")
    died = set(state.died)
    sensors = tuple(replace(s, alive=False) if s.id in died else s for s in scenario.sensors)
    try:
        return replace(scenario, sensors=sensors + tuple(state.added))
    except ValueError as exc:
        raise ScenarioError(f"fleet state: {exc}") from None


def replan(scenario: Scenario, previous: Plan, state: FleetState, settings: PlannerSettings,
           stop: Callable[[float], bool] | None = None, progress: Callable | None = None) -> Plan:
    """A new plan (id ``previous.plan_id + 1``) for the live UAVs of ``state``; check it with
    :func:`.plan.check_plan` against :func:`updated_scenario`."""
    started, cpu_started = time.perf_counter(), time.thread_time()
    stages = Stages()
    with stages.time("collection points"):
        sc = updated_scenario(scenario, state)
        collected = set(previous.collected) | set(state.collected)
        todo = {s.id: s for s in sc.sensors if s.alive and s.id not in collected}
        cps: list[CollectionPoint] = []
        previous_route: dict[str, list[int]] = {}
        kept = [(u.uav_id, st.x, st.y, st.sensor_ids) for u in previous.uavs for st in u.stops]
        kept += [(None, c["x"], c["y"], c["sensor_ids"]) for c in previous.unvisited]
        for uav_id, x, y, sensor_ids in kept:
            rest = [todo[i] for i in sensor_ids if i in todo]
            if rest:
                if uav_id is not None:
                    previous_route.setdefault(uav_id, []).append(len(cps))
                cps.append(CollectionPoint(len(cps), x, y, tuple(s.id for s in rest), sc.hover.hover_time(rest),
                                           float(sum(s.rho for s in rest))))
        covered = {i for c in cps for i in c.sensor_ids}
        leftover = [s for s in todo.values() if s.id not in covered]
        new, excluded = permitted_points(sc, collection_points(sc, settings.search.seed, sensors=leftover,
                                                               deadline=settings.deadline(started, CP_SHARE)))
        cps += [replace(c, id=len(cps) + c.id) for c in new]

    by_id = {u.id: u for u in sc.uavs}
    unknown = [st.uav_id for st in state.uavs if st.uav_id not in by_id]
    if unknown:
        raise ScenarioError(f"fleet state: uavs: unknown UAV id {unknown[0]!r}")
    live = [st for st in state.uavs if st.alive]
    uavs = [by_id[st.uav_id] for st in live]
    takeoff = [0.0 if st.airborne else u.t0_s / 2 for st, u in zip(live, uavs)]
    with stages.time("problem"):
        problem, cps, late, note = problem_within(
            sc, cps, settings.deadline(started, AIRSPACE_SHARE), uavs=uavs,
            starts=np.array([(st.x, st.y) for st in live]).reshape(-1, 2),
            budgets=np.array([max(0.0, st.battery_s - u.reserve_s) for st, u in zip(live, uavs)]),
            fixed_times=np.array([t + u.t0_s / 2 for t, u in zip(takeoff, uavs)]),
        )
    with stages.time("SN-groups"):
        by = groups_deadline(settings, started, problem, cpu_started)
        groups = sn_groups(problem, cps, settings.search.seed,
                           deadline=None if by is None else min(by, settings.deadline(started, REPLAN_GROUPS_SHARE)))
    warm = [previous_route.get(u.id, []) if cps else [] for u in uavs]  # the search repairs what no longer fits
    routes, history, searched = search_within(settings, started, problem, groups, stages, cpu_started,
                                              warm_start=warm, stop=stop, progress=progress)
    note, excluded = note or searched, {**excluded, **late}
    live_ids = {st.uav_id for st in live}
    return make_plan(sc, settings, previous.plan_id + 1, cps, problem, routes, groups,
                     uav_ids=[u.id for u in uavs], takeoff_s=takeoff, history=history, note=note,
                     dead_uavs=[u.id for u in sc.uavs if u.id not in live_ids], collected=sorted(collected),
                     start_time_s=state.time_s, excluded=excluded)

