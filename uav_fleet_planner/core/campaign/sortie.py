"""One sortie: the network's state at a launch as a scenario, and its plan by one method.

Every method plans on the same collection points (those of the alive sensors, recomputed only
when a sensor dies), the same hover model and the same fleet; they differ in the prize of each
sensor and in how the routes are built (the orienteering search, a greedy insertion, or a
router such as the PyVRP model of the bench extra).

A read uploads what is in the buffer when the UAV hovers there, so a hover lasts
``hello_s + bytes / link_rate_Bps`` with the bytes *at the read*. The routes are searched with
each collection point's hover predicted at an expected read time (:func:`read_offset`); once
the routes are known, :func:`timed_reads` re-predicts every read along each route, hover by
hover, and drops the stops of a route that the longer hovers would push past its budget (the
look-ahead first places such stops again where they fit, :func:`place_cut_stops`). In the
first sortie the look-ahead orders its routes twice, with and without urgent stops taking the
place of cheap ones on full routes, and keeps the order whose re-predicted reads leave least to
overflow in the first sortie's window (:func:`_least_loss`). The plan carries these hovers,
and the campaign reads each sensor at its planned time.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from ..collection_points import CollectionPoint, collection_points
from ..pipeline import PlannerSettings, build_problem, make_plan, sn_groups
from ..plan import Plan
from ..problem import Problem, Routes
from ..scenario import Scenario
from ..search import SearchSettings, solve
from .baselines import most_overdue_first, myopic_prizes, overdue
from .lookahead import lookahead_prizes, loss_either_way, read_offset
from .order import order_for_overflow, overflow_onset
from .network import NetworkState, SensorModel
from .settings import CampaignSettings, Method


#: Why the look-ahead leaves a sensor for a later sortie.
CAN_WAIT = "can wait: its buffer holds out until a later sortie"


#: Bytes per unit of the look-ahead's prizes as the search sees them (MB: in bytes, the search's
#: route-pool linear programme is badly scaled and slow).
PRIZE_BYTES = 1e6


#: Bytes per second of read delay that data as old as its ``max_age`` weighs in the reading order.
AGE_BYTES = 1.0


#: Why a stop left its route: the hovers re-predicted at the reads made it too long.
HOVER_SHORT = "battery short: the buffers would have grown past what the route can upload"


@dataclass(frozen=True)
class Read:
    """Sensor ``index`` (scenario order) is read at ``time_s``, uploading ``bytes`` (predicted)."""

    time_s: float
    index: int
    bytes: float


@dataclass(frozen=True)
class Sortie:
    """Sortie ``index`` launched at ``launch_s``; its last UAV lands at ``landing_s``."""

    index: int
    launch_s: float
    landing_s: float
    scenario: Scenario  # the network at the launch, UAVs at their take-off points
    plan: Plan
    reads: tuple[Read, ...]  # planned, in time order
    planning_s: float = field(compare=False)  # wall-clock time its planning took


@dataclass(frozen=True, eq=False)
class SortieInputs:
    """What a router needs to route one sortie: the network, its model and state at the launch."""

    sortie: Scenario
    cps: list[CollectionPoint]  # hovers predicted at the expected read times
    problem: Problem
    model: SensorModel
    state: NetworkState
    settings: CampaignSettings
    launch_s: float
    seed: int


#: Routes one sortie (vehicle ``k`` of ``inputs.problem`` is UAV ``k`` of the sortie).
Router = Callable[[SortieInputs], Routes]


def sortie_scenario(scenario: Scenario, state: NetworkState, from_dock: bool) -> Scenario:
    """``scenario`` with every sensor as it stands in ``state`` and, when ``from_dock``, the UAVs on
    the dock (a sortie after the first takes off where the previous one landed)."""
    sensors = tuple(
        replace(s, buffer_fill=float(min(state.level[i] / s.buffer_bytes, 1.0)) if s.buffer_bytes > 0 else 0.0,
                last_read_s=float(max(state.time_s - state.fresh_s[i], 0.0)),
                residual_energy=float(np.clip(state.energy[i], 0.0, 1.0)), alive=bool(state.alive[i]))
        for i, s in enumerate(scenario.sensors))
    uavs = tuple(replace(u, start_x=scenario.dock_x, start_y=scenario.dock_y) for u in scenario.uavs) \
        if from_dock else scenario.uavs
    return replace(scenario, sensors=sensors, uavs=uavs)


def expected_bytes(scenario: Scenario, model: SensorModel, state: NetworkState,
                   settings: CampaignSettings) -> np.ndarray:
    """(n,) the bytes each buffer is predicted to hold at its expected read in the sortie
    launched at ``state.time_s`` (what its hover is searched with)."""
    _, offset = read_offset(scenario, settings, (scenario.dock_x, scenario.dock_y))
    return model.level_at(state, state.time_s + offset)


class CollectionPointCache:
    """Collection points of the alive sensors, clustered once per set of alive sensors."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self._members: dict[tuple[int, ...], list[CollectionPoint]] = {}

    def points(self, sortie: Scenario, prizes: Sequence[float], data_bytes: Sequence[float]) -> list[CollectionPoint]:
        """The CPs of ``sortie``'s alive sensors, each with the hover of its sensors' ``data_bytes``
        and their ``prizes`` summed (both per sensor, in scenario order)."""
        alive = tuple(s.id for s in sortie.sensors if s.alive)
        if alive not in self._members:
            self._members[alive] = collection_points(sortie, self.seed)
        prize = {s.id: float(p) for s, p in zip(sortie.sensors, prizes)}
        held = {s.id: float(b) for s, b in zip(sortie.sensors, data_bytes)}
        return [replace(c, hover_s=_hover(sortie, {i: held[i] for i in c.sensor_ids}),
                        priority=sum(prize[i] for i in c.sensor_ids)) for c in self._members[alive]]


def _hover(sortie: Scenario, data_bytes: dict[int, float]) -> float:
    """The hover that reads sensor id -> bytes (the scenario's hover model, rounding included)."""
    return sortie.hover.hover_time_of(
        s.buffer_bytes * min(data_bytes[s.id] / s.buffer_bytes, 1.0) if s.buffer_bytes > 0 else 0.0
        for s in map(sortie.sensor, data_bytes))


def timed_reads(inputs: SortieInputs, routes: Routes) -> tuple[list[CollectionPoint], Routes, list[Read]]:
    """Every read along ``routes`` re-predicted hover by hover from the launch: the CPs with the
    hovers of the bytes at their reads, the routes cut to their budgets, the reads in time order."""
    cps, kept, reads = list(inputs.cps), [], []
    for k, route in enumerate(routes):
        stops, route_reads, stays, _ = _timed_route(inputs, k, route)
        for v in stops:
            cps[v] = replace(cps[v], hover_s=stays[v])
        kept.append(stops)
        reads += route_reads
    return cps, kept, sorted(reads, key=lambda r: (r.time_s, r.index))


def _timed_route(inputs: SortieInputs, k: int, route: Sequence[int]
                 ) -> tuple[list[int], list[Read], dict[int, float], float]:
    """UAV ``k`` flies ``route`` with each hover re-predicted at its read: the stops within its
    budget, their reads, CP -> hover and the landing (campaign time)."""
    sortie, problem, model, state = inputs.sortie, inputs.problem, inputs.model, inputs.state
    index = {s.id: i for i, s in enumerate(sortie.sensors)}
    hover, death = sortie.hover, model.death_time(state)
    t, pos, stops, reads, stays = inputs.launch_s + problem.fixed_time[k] / 2, problem.start_xy[k], [], [], {}
    for v in route:
        arrival = t + float(np.hypot(*(problem.xy[v] - pos))) / problem.speed[k]
        u, got, at = arrival, {}, []
        for sid in inputs.cps[v].sensor_ids:
            u += hover.hello_s
            i = index[sid]
            got[sid] = float(min(model.capacity[i], state.level[i] + model.rate[i] * (u - state.time_s))
                             if state.alive[i] and death[i] > u else 0.0)  # as model.level_at
            at.append(Read(u, index[sid], got[sid]))
            u += got[sid] / hover.link_rate_Bps
        stay = _hover(sortie, got)
        home = arrival + stay + float(problem.dist_end[k, v]) / problem.speed[k] + problem.fixed_time[k] / 2
        if home - inputs.launch_s > problem.budget[k] + 1e-9:
            continue
        stays[v], t, pos = stay, arrival + stay, problem.xy[v]
        stops.append(v)
        reads += at
    home = t + (float(problem.dist_end[k, stops[-1]]) / problem.speed[k] + problem.fixed_time[k] / 2 if stops else 0.0)
    return stops, reads, stays, home


def place_cut_stops(inputs: SortieInputs, routes: Routes) -> Routes:
    """``routes`` with the stops that the hovers re-predicted at the reads push past a budget
    taken out and each placed again, the one whose skip loss is largest first, where it fits
    with those hovers, adds least to what the route's reads lose, then lengthens it least
    (left out when it fits nowhere)."""
    kept = [_timed_route(inputs, k, r)[0] for k, r in enumerate(routes)]
    cut = [v for r, k in zip(routes, kept) for v in r if v not in k]
    skip = _skip_loss(inputs)
    for v in sorted(cut, key=lambda v: -skip[v]):
        best = None
        for k, route in enumerate(kept):
            _, reads, _, landing = _timed_route(inputs, k, route)
            base = _read_loss(inputs, reads)
            for j in range(len(route) + 1):
                trial = route[:j] + [v] + route[j:]
                stops, reads, _, home = _timed_route(inputs, k, trial)
                cost = (_read_loss(inputs, reads) - base, home - landing)
                if stops == trial and (best is None or cost < best[0]):
                    best = (cost, k, trial)
        if best is not None:
            kept[best[1]] = best[2]
    return kept


def _least_loss(inputs: SortieInputs, candidates: Sequence[Routes]) -> Routes:
    """The first of ``candidates`` whose reads, re-predicted hover by hover, leave least to
    overflow within one battery of the launch (the first sortie's window)."""
    model, state = inputs.model, inputs.state
    end = state.time_s + max(u.budget_s for u in inputs.sortie.uavs)
    death = model.death_time(state)

    def loss(routes: Routes) -> float:
        until = np.full(model.n, end)
        for r in timed_reads(inputs, routes)[2]:
            until[r.index] = min(until[r.index], r.time_s)
        raw = state.level + model.rate * np.maximum(np.minimum(until, death) - state.time_s, 0.0)
        return float(np.maximum(raw - model.capacity, 0.0)[state.alive].sum())

    return min(candidates, key=loss)


def _read_loss(inputs: SortieInputs, reads: Sequence[Read]) -> float:
    """Bytes the sensors of ``reads`` lose by them: overflow before the read, the whole buffer
    when the sensor dies first."""
    model, state = inputs.model, inputs.state
    i = np.array([r.index for r in reads], dtype=int)
    t = np.array([r.time_s for r in reads], dtype=float)
    death = model.death_time(state)[i]
    raw = state.level[i] + model.rate[i] * (np.minimum(t, death) - state.time_s)
    return float(np.sum(np.maximum(raw - model.capacity[i], 0.0) + np.where(t >= death, np.minimum(raw, model.capacity[i]),
                                                                             0.0)))


def method_prizes(method: Method, scenario: Scenario, sortie: Scenario, model: SensorModel, state: NetworkState,
                  settings: CampaignSettings) -> np.ndarray:
    """(n,) per sensor: the method's prize (look-ahead: in units of :data:`PRIZE_BYTES`, myopic) or
    urgency (most-overdue-first); the PyVRP model prices its own clients (zeros here)."""
    if method is Method.LOOKAHEAD:
        return lookahead_prizes(scenario, model, state, settings, (scenario.dock_x, scenario.dock_y)) / PRIZE_BYTES
    if method is Method.MYOPIC:
        return myopic_prizes(sortie)
    if method is Method.PYVRP:
        return np.zeros(model.n)
    return overdue(sortie)


def plan_sortie(method: Method, inputs: SortieInputs, index: int, plan_id: int | None = None,
                router: Router | None = None) -> tuple[Plan, list[Read]]:
    """The plan (id ``plan_id``, default ``index``) of sortie ``index`` over ``inputs.cps``
    (prizes set) and its reads; the look-ahead orders each route by the sensors' overflow,
    the PyVRP method routes with ``router``. Times are campaign times."""
    sortie, cps, problem, settings = inputs.sortie, inputs.cps, inputs.problem, inputs.settings
    search = SearchSettings(population=settings.population, generations=settings.generations, seed=inputs.seed)
    groups, history = [[] for _ in sortie.uavs], []
    if method is Method.OVERDUE:
        late = dict(zip((s.id for s in sortie.sensors), overdue(sortie)))
        routes = most_overdue_first(problem, [max(late[i] for i in c.sensor_ids) for c in cps])
    elif method is Method.PYVRP:
        if router is None:
            raise ValueError("method pyvrp: needs the PyVRP router of the bench extra (uav_fleet_planner.bench)")
        routes = router(inputs)
    else:
        groups = sn_groups(problem, cps, search.seed)
        result = solve(problem, search, groups=groups)
        routes, history = result.routes, result.history
        if method is Method.LOOKAHEAD:
            routes = _least_loss(inputs, [
                place_cut_stops(inputs, order_for_overflow(problem, routes, *_overflow_inputs(inputs),
                                                           prizes=_skip_loss(inputs), spare=_oldest_first(inputs),
                                                           aged=_age_weight(inputs), evict=evict))
                for evict in ((False, True) if inputs.launch_s == 0 else (False,))])
    timed, kept, reads = timed_reads(inputs, routes)
    cut = {i for r, k in zip(routes, kept) for v in set(r) - set(k) for i in cps[v].sensor_ids}
    problem = build_problem(sortie, timed)
    plan = make_plan(sortie, PlannerSettings(search), index if plan_id is None else plan_id, timed, problem, kept,
                     groups, uav_ids=[u.id for u in sortie.uavs], takeoff_s=[u.t0_s / 2 for u in sortie.uavs],
                     history=history, start_time_s=inputs.launch_s)
    abandoned = {**plan.abandoned, **{i: HOVER_SHORT for i in cut}}
    if method is Method.LOOKAHEAD:  # left out because nothing is at risk, not for want of battery
        abandoned.update({i: CAN_WAIT for c in cps if c.priority == 0 for i in c.sensor_ids
                          if i in abandoned and i not in cut and sortie.sensor(i).alive})
    return replace(plan, abandoned=abandoned), reads


def _skip_loss(inputs: SortieInputs) -> np.ndarray:
    """(CPs,) what leaving each CP out of this sortie loses by the next sortie's read, as the
    reading order counts a stop's loss: its prize plus what its sensors lose either way."""
    sortie = inputs.sortie
    either = loss_either_way(sortie, inputs.model, inputs.state, inputs.settings, (sortie.dock_x, sortie.dock_y))
    index = {s.id: k for k, s in enumerate(sortie.sensors)}
    return np.array([c.priority * PRIZE_BYTES + sum(either[index[i]] for i in c.sensor_ids) if c.priority > 0 else 0.0
                     for c in inputs.cps])


def _oldest_first(inputs: SortieInputs) -> list[int]:
    """The CPs whose sensors all live through the look-ahead's sorties, the one whose data is
    oldest first (to fill idle battery; a dying sensor is left for its read before it dies)."""
    index = {s.id: k for k, s in enumerate(inputs.sortie.sensors)}
    state, settings = inputs.state, inputs.settings
    uav = max(inputs.sortie.uavs, key=lambda u: u.budget_s)
    lives = inputs.model.death_time(state) > state.time_s + (settings.lookahead_sorties + 1) * (
        uav.budget_s + settings.recharge_s)
    age = {v: max((state.time_s - state.fresh_s[index[i]] for i in c.sensor_ids), default=None)
           if all(lives[index[i]] and state.alive[index[i]] for i in c.sensor_ids) else None
           for v, c in enumerate(inputs.cps)}
    return sorted((v for v, a in age.items() if a is not None), key=lambda v: -age[v])


def _age_weight(inputs: SortieInputs) -> np.ndarray:
    """Per sensor on a CP (as :func:`_overflow_inputs` lists them): the bytes a second of delay
    to its read weighs in the reading order, its data age at the launch over its ``max_age``
    times :data:`AGE_BYTES` (the oldest data read first where that loses no bytes)."""
    state, index = inputs.state, {s.id: k for k, s in enumerate(inputs.sortie.sensors)}
    age = AGE_BYTES * np.where(state.alive, (state.time_s - state.fresh_s) / inputs.model.max_age, 0.0)
    return np.array([age[index[i]] for c in inputs.cps for i in c.sensor_ids], dtype=float)


def _overflow_inputs(inputs: SortieInputs) -> tuple[np.ndarray, ...]:
    """Per sensor on a CP: its node, overflow onset, rate, the read time before which it would
    overflow again before the next sortie's expected read, its death and the bytes it would
    hold then (times relative to the CP's arrival), as :func:`order_for_overflow` takes them."""
    sortie, model, state = inputs.sortie, inputs.model, inputs.state
    index = {s.id: k for k, s in enumerate(sortie.sensors)}
    full = overflow_onset(state.level, model.rate, model.capacity)
    _, offset = read_offset(sortie, inputs.settings, (sortie.dock_x, sortie.dock_y))
    uav = max(sortie.uavs, key=lambda u: u.budget_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        fill = np.where(model.rate > 0, model.capacity / model.rate, np.inf)
    late = uav.budget_s + inputs.settings.recharge_s + offset - fill
    death = model.death_time(state) - state.time_s
    death = np.where(death < uav.budget_s + inputs.settings.recharge_s + offset, death, np.inf)  # before the next read
    held = np.minimum(state.level + model.rate * np.maximum(death, 0.0), model.capacity)
    node_of, onset, late_of, rate_of, death_of, held_of = [], [], [], [], [], []
    for v, c in enumerate(inputs.cps):
        done = 0.0
        for i in c.sensor_ids:
            done += sortie.hover.hello_s
            node_of.append(v)
            onset.append(full[index[i]] - done)
            late_of.append(late[index[i]] - done)
            rate_of.append(model.rate[index[i]])
            death_of.append(death[index[i]] - done)
            held_of.append(held[index[i]])
            done += state.level[index[i]] / sortie.hover.link_rate_Bps
    return (np.array(node_of, dtype=int), np.array(onset), np.array(rate_of), np.array(late_of),
            np.array(death_of), np.array(held_of))
