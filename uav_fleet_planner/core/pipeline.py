"""From a scenario to a mission plan: collection points -> Problem -> SN-groups -> search -> Plan.

Each collection point becomes a visit node with prize = summed sensor priority and service =
hover time; each UAV a vehicle from its start to the dock with budget ``T_max - reserve`` and
fixed time ``t0`` (half spent taking off, half landing). Precedence-based k-means splits the
collection points into one SN-group per UAV (assigned by start-to-centroid distance); the
non-collaborative search keeps each UAV inside its group, the collaborative one starts from them.

With no-fly zones or a geofence (:attr:`.scenario.Scenario.airspace`) a collection point in a
zone's margin moves to the nearest permitted point within link range of all its sensors (its
sensors are abandoned with :data:`NO_PERMITTED_POINT` when there is none), distances are the
shortest allowed paths and every stop is preceded by the turn points of its path, stops with no
sensors and no hover (:data:`.plan.TURN_POINT_CP_ID`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from .collection_points import CollectionPoint, collection_points
from .grouping import assign_groups, priority_kmeans
from .metrics import route_metrics
from .plan import SENSOR_DEAD, TURN_POINT_CP_ID, Plan, Stop, UavPlan
from .problem import Problem, Routes
from .scenario import Scenario, Uav
from .search import SearchSettings, Stages, solve

#: Reasons an alive sensor is left out of a plan.
OUT_OF_REACH = "outside every UAV's reach"
FLEET_SHORT = "not enough battery in the fleet"
GROUP_SHORT = "not enough battery in its group's UAV"
GROUP_OUT_OF_REACH = "outside its group's UAV's reach"
NO_UAV = "no UAV left"
TIME_SHORT = "time limit too short to plan it"
NO_PERMITTED_POINT = "its collection point is in a no-fly zone or outside the geofence, with no permitted point in link range"


@dataclass(frozen=True)
class PlannerSettings:
    """How to plan: the search's settings (held, not copied); ``search.time_limit`` caps the
    whole pipeline here, collection points and grouping included."""

    search: SearchSettings = field(default_factory=SearchSettings)

    def __post_init__(self) -> None:
        if not isinstance(self.search, SearchSettings):
            raise ValueError(f"search: expected SearchSettings, got {type(self.search).__name__}")

    def deadline(self, started: float, share: float = 1.0) -> float | None:
        """perf_counter time by which ``share`` of ``time_limit`` since ``started`` is spent."""
        return None if self.search.time_limit is None else started + share * self.search.time_limit

    def search_until(self, deadline: float | None) -> SearchSettings:
        """The search's settings with the time left until ``deadline`` (at least 1 us)."""
        if deadline is None:
            return self.search
        return replace(self.search, time_limit=max(deadline - time.perf_counter(), 1e-6))


#: Shares of a time limit by which the collection points and the SN-groups should be done; the
#: rest, less :func:`plan_reserve`, is the search's.
CP_SHARE = 0.4
GROUPS_SHARE = 0.5
#: Share of a time limit by which the shortest paths around the no-fly zones must be found.
AIRSPACE_SHARE = 0.75
#: The note of a plan whose time limit ended before the paths around the no-fly zones were found.
AIRSPACE_SHORT_NOTE = "time limit too short to plan around the no-fly zones: the routes are empty"
#: The note of a plan whose time limit ended before the search could insert anything.
EMPTY_PLAN_NOTE = "time limit too short for a first feasible plan: the routes are empty (trivially feasible)"


#: Seconds per entry of the search's (n + 2q)^2 distance matrix, allocation included: 4-25 ns
#: measured on 3,440 nodes (the first allocation of the 95 MB is the slowest).
MATRIX_SECONDS_PER_ENTRY = 2e-8


#: Share of a time limit :func:`plan_reserve` keeps back at most, however slowly the process runs.
MAX_RESERVE_SHARE = 0.5


def plan_reserve(problem: Problem, limit: float, cpu_share: float = 1.0) -> float:
    """Seconds kept back from the search for the local-search pass under way at the deadline and
    for turning the routes into a :class:`Plan`: 1 ms per collection point (10,000 sensors x 50
    UAVs overran by 3.4 s with 0.2 ms at load 14), at most a fifth of the ``limit``, at full
    speed; divided by ``cpu_share``, the share of a core the plan has had so far (that work takes
    longer on a busy machine: at 5,000 sensors x 50 UAVs a re-plan in a node overran its 0.5 s by
    0.4-0.6 s when it had a third of a core), at most :data:`MAX_RESERVE_SHARE` of the ``limit``."""
    full_speed = min(0.02 + 1e-3 * problem.n, 0.2 * limit)
    return min(full_speed / min(max(cpu_share, 1e-3), 1.0), MAX_RESERVE_SHARE * limit)


def cpu_share(started: float, cpu_started: float | None) -> float:
    """The share of a core this thread has had since ``started`` (perf_counter), when it had used
    ``cpu_started`` (thread_time) CPU seconds; 1 when not known."""
    wall = time.perf_counter() - started
    if cpu_started is None or wall <= 0.0:
        return 1.0
    return min(1.0, (time.thread_time() - cpu_started) / wall)


def matrix_seconds(problem: Problem) -> float:
    """Predicted seconds to build the search's distance matrix of ``problem``."""
    return MATRIX_SECONDS_PER_ENTRY * (problem.n + 2 * problem.q) ** 2


def search_end(settings: PlannerSettings, started: float, problem: Problem,
               cpu_started: float | None = None) -> float | None:
    """perf_counter time at which the search must stop: the limit less :func:`plan_reserve` (at
    the share of a core had since ``started``, :func:`cpu_share`)."""
    end = settings.deadline(started)
    if end is None:
        return None
    return end - plan_reserve(problem, settings.search.time_limit, cpu_share(started, cpu_started))


def groups_deadline(settings: PlannerSettings, started: float, problem: Problem,
                    cpu_started: float | None = None) -> float | None:
    """When the SN-groups must be done: by :data:`GROUPS_SHARE` of the limit, and early enough to
    leave the search time to build its distance matrix."""
    end = search_end(settings, started, problem, cpu_started)
    return None if end is None else min(settings.deadline(started, GROUPS_SHARE), end - matrix_seconds(problem))


def search_within(settings: PlannerSettings, started: float, problem: Problem, groups: list[list[int]],
                  stages: Stages | None = None, cpu_started: float | None = None, **kwargs) -> tuple[Routes, list, str]:
    """:func:`solve` in what is left of the time limit since ``started`` less :func:`plan_reserve`
    (``cpu_started``: the thread's CPU seconds at ``started``, for its share of a core):
    the routes, their history and the plan's note (:data:`EMPTY_PLAN_NOTE` when the time ran
    out with something to visit and nothing planned, or when what is left would not even build the
    search's distance matrix). With no time left a ``warm_start`` (a re-plan's previous routes)
    is still repaired and returned, rather than nothing.

    Under a time limit the note also says how much of it each stage used (:func:`stage_note`):
    those timed in ``stages`` (or, without, all since ``started`` as one), then the search's."""
    stages = Stages() if stages is None else stages
    if not stages.seconds:
        stages.add("before the search", time.perf_counter() - started)
    end = search_end(settings, started, problem, cpu_started)
    if end is not None and time.perf_counter() + matrix_seconds(problem) >= end and kwargs.get("warm_start") is None:
        empty: Routes = [[] for _ in range(problem.q)]
        return empty, [], stage_note(settings, stages, EMPTY_PLAN_NOTE if problem.n and problem.q else "")
    result = solve(problem, settings.search_until(end), groups=groups, **kwargs)
    for name, seconds in result.stages.seconds.items():
        stages.add(name, seconds)
    ran_out = end is not None and time.perf_counter() >= end
    nothing = problem.n and problem.q and not any(result.routes)
    return result.routes, result.history, stage_note(settings, stages, EMPTY_PLAN_NOTE if ran_out and nothing else "")


def stage_note(settings: PlannerSettings, stages: Stages, note: str = "") -> str:
    """``note``, followed under a time limit by the seconds each stage of ``stages`` used of it."""
    if settings.search.time_limit is None:
        return note
    used = stages.summary(settings.search.time_limit)
    return f"{note}; {used}" if note else used


def is_empty_plan_note(note: str) -> bool:
    """Whether a plan's note says the time ran out before a first feasible plan."""
    return note.startswith(EMPTY_PLAN_NOTE)


def permitted_points(scenario: Scenario, cps: Sequence[CollectionPoint]) -> tuple[list[CollectionPoint], dict[int, str]]:
    """``cps`` with each one in a zone's margin (or outside the shrunk fence) moved to the nearest
    permitted point within link range of all its sensors, renumbered; and sensor id -> reason for
    the sensors of those that have no such point."""
    airspace = scenario.airspace
    if airspace.empty:
        return list(cps), {}
    kept: list[CollectionPoint] = []
    lost: dict[int, str] = {}
    for c in cps:
        within = [(scenario.sensor(i).x, scenario.sensor(i).y) for i in c.sensor_ids]
        p = airspace.permitted_point(c.x, c.y, within, scenario.link_range_m)
        if p is None:
            lost.update({i: NO_PERMITTED_POINT for i in c.sensor_ids})
        else:
            kept.append(replace(c, id=len(kept), x=p[0], y=p[1]))
    return kept, lost


def build_problem(scenario: Scenario, cps: Sequence[CollectionPoint], uavs: Sequence[Uav] | None = None,
                  starts: np.ndarray | None = None, budgets: np.ndarray | None = None,
                  fixed_times: np.ndarray | None = None, deadline: float | None = None) -> Problem:
    """The routing problem of visiting ``cps`` with ``uavs`` (default: the whole fleet);
    ``starts``, ``budgets`` and ``fixed_times`` override the UAVs' own (for a re-plan). With
    no-fly zones the distances are the shortest allowed paths (none needed with no ``cps``: no
    route is flown), raising TimeoutError when they are not done by ``deadline``."""
    uavs = list(scenario.uavs if uavs is None else uavs)
    xy = np.array([(c.x, c.y) for c in cps]).reshape(-1, 2)
    start_xy = np.array([(u.start_x, u.start_y) for u in uavs]).reshape(-1, 2) if starts is None else starts
    end_xy = np.tile([scenario.dock_x, scenario.dock_y], (len(uavs), 1))
    detours = None
    if not scenario.airspace.empty and len(cps):
        detours = scenario.airspace.detours(np.vstack([xy, np.asarray(start_xy).reshape(-1, 2), end_xy]), deadline)
    return Problem(
        xy=xy,
        prize=np.array([c.priority for c in cps]),
        service=np.array([c.hover_s for c in cps]),
        start_xy=start_xy,
        end_xy=end_xy,
        detours=detours,
        speed=np.array([u.speed_mps for u in uavs]),
        budget=np.array([u.budget_s for u in uavs]) if budgets is None else budgets,
        fixed_time=np.array([u.t0_s for u in uavs]) if fixed_times is None else fixed_times,
        name=scenario.name,
    )


def problem_within(scenario: Scenario, cps: Sequence[CollectionPoint], deadline: float | None,
                   **kwargs) -> tuple[Problem, list[CollectionPoint], dict[int, str], str]:
    """:func:`build_problem` with the shortest paths around the zones done by ``deadline``; when
    they are not, a problem of no collection points, their sensors as :data:`TIME_SHORT` and
    :data:`AIRSPACE_SHORT_NOTE` (problem, collection points, sensors left out, note)."""
    try:
        return build_problem(scenario, cps, deadline=deadline, **kwargs), list(cps), {}, ""
    except TimeoutError:
        lost = {i: TIME_SHORT for c in cps for i in c.sensor_ids}
        return build_problem(scenario, [], **kwargs), [], lost, AIRSPACE_SHORT_NOTE


def sn_groups(problem: Problem, cps: Sequence[CollectionPoint], seed: int,
              deadline: float | None = None) -> list[list[int]]:
    """Node indices of the SN-group of every vehicle (precedence-based k-means, optimal assignment)."""
    if problem.n == 0 or problem.q == 0:
        return [[] for _ in range(problem.q)]
    mean_rho = np.array([c.priority / len(c.sensor_ids) for c in cps])
    labels = priority_kmeans(problem.xy, mean_rho, problem.q, seed, deadline=deadline)
    members = [np.flatnonzero(labels == g) for g in range(labels.max() + 1)]
    owner = assign_groups([problem.xy[m] for m in members], problem.start_xy)
    return [members[g].tolist() if g >= 0 else [] for g in owner]


def plan_mission(scenario: Scenario, settings: PlannerSettings, plan_id: int = 0,
                 stop: Callable[[float], bool] | None = None, progress: Callable | None = None) -> Plan:
    """Plan the whole mission of ``scenario`` from the UAVs' starts.

    ``settings.search.time_limit`` caps the whole call: collection points, grouping and search
    each get a share of it and fall back to faster methods when they would overrun it, and the
    plan says so (:attr:`Plan.note`) when not even a first feasible plan could be made.
    """
    started, cpu_started = time.perf_counter(), time.thread_time()
    seed = settings.search.seed
    stages = Stages()
    with stages.time("collection points"):
        cps, excluded = permitted_points(scenario, collection_points(scenario, seed,
                                                                     deadline=settings.deadline(started, CP_SHARE)))
    with stages.time("problem"):
        problem, cps, late, note = problem_within(scenario, cps, settings.deadline(started, AIRSPACE_SHARE))
    with stages.time("SN-groups"):
        groups = sn_groups(problem, cps, seed, deadline=groups_deadline(settings, started, problem, cpu_started))
    routes, history, searched = search_within(settings, started, problem, groups, stages, cpu_started, stop=stop,
                                              progress=progress)
    note, excluded = note or searched, {**excluded, **late}
    half = [u.t0_s / 2 for u in scenario.uavs]
    return make_plan(scenario, settings, plan_id, cps, problem, routes, groups,
                     uav_ids=[u.id for u in scenario.uavs], takeoff_s=half, history=history, note=note,
                     excluded=excluded)


def make_plan(scenario: Scenario, settings: PlannerSettings, plan_id: int, cps: Sequence[CollectionPoint],
              problem: Problem, routes: Routes, groups: list[list[int]], uav_ids: list[str],
              takeoff_s: Sequence[float], history: list, dead_uavs: Sequence[str] = (),
              collected: Sequence[int] = (), start_time_s: float = 0.0, note: str = "",
              excluded: dict[int, str] | None = None) -> Plan:
    """The :class:`Plan` of ``routes`` (vehicle ``k`` of ``problem`` is UAV ``uav_ids[k]``), with
    planned times from ``start_time_s``, the turn points of detours as stops, abandoned sensors
    with reasons (``excluded``: those of no collection point, and why), metrics and history."""
    n, q = problem.n, problem.q
    flights = []  # per UAV: its visits, a Stop's fields but lat, lon
    for k, route in enumerate(routes):
        t = start_time_s + float(takeoff_s[k])
        pos = tuple(problem.start_xy[k])
        visits: list[tuple[int, list[int], float, float, float, float]] = []
        prev = n + k
        for i in [*route, n + q + k] if len(route) else []:  # an empty route is not flown
            for turn in problem.via(prev, i):
                t += math.dist(pos, turn) / float(problem.speed[k])
                visits.append((TURN_POINT_CP_ID, [], turn[0], turn[1], t, t))
                pos = turn
            if i < n:
                cp = cps[i]
                t += math.dist(pos, (cp.x, cp.y)) / float(problem.speed[k])
                visits.append((cp.id, list(cp.sensor_ids), cp.x, cp.y, t, t + cp.hover_s))
                t, pos = t + cp.hover_s, (cp.x, cp.y)
            prev = i
        flights.append(visits)
    latlon = iter(scenario.to_geodetic_many([(x, y) for visits in flights for _, _, x, y, _, _ in visits]))  # one pass
    uav_plans = []
    for k, (uav_id, visits) in enumerate(zip(uav_ids, flights)):
        stops = [Stop(cp_id, ids, x, y, *next(latlon), arrival, departure)
                 for cp_id, ids, x, y, arrival, departure in visits]
        uav_plans.append(UavPlan(uav_id, stops, float(problem.start_xy[k, 0]), float(problem.start_xy[k, 1]),
                                 scenario.dock_x, scenario.dock_y, float(problem.speed[k]), float(takeoff_s[k]),
                                 float(problem.fixed_time[k] - takeoff_s[k]), float(problem.budget[k])))
    for uav_id in dead_uavs:
        uav = scenario.uav(uav_id)
        uav_plans.append(UavPlan(uav_id, [], uav.start_x, uav.start_y, scenario.dock_x, scenario.dock_y,
                                 uav.speed_mps, 0.0, 0.0, 0.0, alive=False))
    mode = str(settings.search.mode)
    return Plan(plan_id=plan_id, scenario_name=scenario.name, mode=mode, algorithm=str(settings.search.algorithm),
                seed=settings.search.seed, settings=asdict(settings), uavs=uav_plans,
                abandoned=dict(sorted({**(excluded or {}), **abandoned_sensors(
                    scenario, cps, problem, routes, groups, settings.search.mode, collected,
                    unplanned=is_empty_plan_note(note))}.items())),
                metrics=route_metrics(scenario, uav_plans, mode, collected, problem, routes).to_dict(),
                history=[asdict(h) for h in history], collected=sorted(collected), start_time_s=start_time_s,
                groups={u: sorted(i for n in g for i in cps[n].sensor_ids) for u, g in zip(uav_ids, groups)},
                note=note, unvisited=unvisited_points(cps, routes))


def unvisited_points(cps: Sequence[CollectionPoint], routes: Routes) -> list[dict]:
    """The collection points no route visits, as :attr:`.plan.Plan.unvisited` keeps them for a
    re-plan (which would otherwise cluster their sensors again)."""
    visited = {i for r in routes for i in r}
    return [{"x": c.x, "y": c.y, "sensor_ids": list(c.sensor_ids)} for i, c in enumerate(cps) if i not in visited]


def abandoned_sensors(scenario: Scenario, cps: Sequence[CollectionPoint], problem: Problem, routes: Routes,
                      groups: list[list[int]], mode: str, collected: Sequence[int] = (),
                      unplanned: bool = False) -> dict[int, str]:
    """Sensor id -> why it is not on any route, for every sensor not visited nor ``collected``;
    ``unplanned``: the time limit ended before the search (:data:`TIME_SHORT` for those in reach)."""
    visited = {i for r in routes for i in r}
    owner = {i: k for k, g in enumerate(groups) for i in g}
    reach = (problem.fixed_time[:, None] + (problem.dist_start + problem.dist_end) / problem.speed[:, None]
             + problem.service[None, :]) <= problem.budget[:, None] + 1e-9
    in_reach = reach.any(axis=0)  # once, not per collection point
    out: dict[int, str] = {}
    for i, cp in enumerate(cps):
        if i in visited:
            continue
        if problem.q == 0:
            reason = NO_UAV
        elif not in_reach[i]:
            reason = OUT_OF_REACH
        elif unplanned:
            reason = TIME_SHORT
        elif mode == "non_collaborative" and i in owner:
            reason = GROUP_SHORT if reach[owner[i], i] else GROUP_OUT_OF_REACH
        else:
            reason = FLEET_SHORT
        out.update({s: reason for s in cp.sensor_ids})
    done = set(collected)
    out.update({s.id: SENSOR_DEAD for s in scenario.sensors if not s.alive and s.id not in done})
    return dict(sorted(out.items()))
