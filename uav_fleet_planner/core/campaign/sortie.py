"""One sortie: the network's state at a launch as a scenario, and its plan by one method.

Every method plans on the same collection points (those of the alive sensors, recomputed only
when a sensor dies), the same hover times (the buffers at the launch) and the same fleet; they
differ only in the prize of each sensor and, for most-overdue-first, in building the routes
without the search.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..collection_points import CollectionPoint, collection_points
from ..pipeline import PlannerSettings, build_problem, make_plan, sn_groups
from ..plan import Plan
from ..scenario import Scenario
from ..search import SearchSettings, solve
from .baselines import most_overdue_first, myopic_prizes, overdue
from .lookahead import lookahead_prizes
from .order import order_for_overflow, overflow_onset
from .network import NetworkState, SensorModel
from .settings import CampaignSettings, Method


#: Why the look-ahead leaves a sensor for a later sortie.
CAN_WAIT = "can wait: its buffer holds out until a later sortie"


@dataclass(frozen=True)
class Sortie:
    """Sortie ``index`` launched at ``launch_s``; its last UAV lands at ``landing_s``."""

    index: int
    launch_s: float
    landing_s: float
    scenario: Scenario  # the network at the launch, UAVs at their take-off points
    plan: Plan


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


class CollectionPointCache:
    """Collection points of the alive sensors, clustered once per set of alive sensors."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self._members: dict[tuple[int, ...], list[CollectionPoint]] = {}

    def points(self, sortie: Scenario, prizes: Sequence[float]) -> list[CollectionPoint]:
        """The CPs of ``sortie``'s alive sensors with its hover times and ``prizes`` (per sensor) summed."""
        alive = tuple(s.id for s in sortie.sensors if s.alive)
        if alive not in self._members:
            self._members[alive] = collection_points(sortie, self.seed)
        prize = {s.id: float(p) for s, p in zip(sortie.sensors, prizes)}
        return [replace(c, hover_s=sortie.hover.hover_time(sortie.sensor(i) for i in c.sensor_ids),
                        priority=sum(prize[i] for i in c.sensor_ids)) for c in self._members[alive]]


def method_prizes(method: Method, scenario: Scenario, sortie: Scenario, model: SensorModel, state: NetworkState,
                  settings: CampaignSettings) -> np.ndarray:
    """(n,) per sensor: the method's prize (look-ahead, myopic) or urgency (most-overdue-first)."""
    if method is Method.LOOKAHEAD:
        return lookahead_prizes(scenario, model, state, settings, (scenario.dock_x, scenario.dock_y))
    if method is Method.MYOPIC:
        return myopic_prizes(sortie)
    return overdue(sortie)


def plan_sortie(method: Method, sortie: Scenario, cps: list[CollectionPoint], settings: CampaignSettings,
                index: int, launch_s: float, rates: np.ndarray, plan_id: int | None = None) -> Plan:
    """The plan (id ``plan_id``, default ``index``) of sortie ``index`` over ``cps`` (prizes set),
    with times from ``launch_s``; the look-ahead then orders each route by the sensors' overflow
    (``rates`` per sensor, bytes/s)."""
    problem = build_problem(sortie, cps)
    search = SearchSettings(population=settings.population, generations=settings.generations,
                            seed=settings.seed + index)
    if method is Method.OVERDUE:
        late = dict(zip((s.id for s in sortie.sensors), overdue(sortie)))
        urgency = [max(late[i] for i in c.sensor_ids) for c in cps]
        routes, groups, history = most_overdue_first(problem, urgency), [[] for _ in sortie.uavs], []
    else:
        groups = sn_groups(problem, cps, search.seed)
        result = solve(problem, search, groups=groups)
        routes, history = result.routes, result.history
        if method is Method.LOOKAHEAD:
            routes = order_for_overflow(problem, routes, *_overflow_inputs(sortie, cps, rates))
    plan = make_plan(sortie, PlannerSettings(search), index if plan_id is None else plan_id, cps, problem, routes,
                     groups, uav_ids=[u.id for u in sortie.uavs], takeoff_s=[u.t0_s / 2 for u in sortie.uavs],
                     history=history, start_time_s=launch_s)
    if method is Method.LOOKAHEAD:  # left out because nothing is at risk, not for want of battery
        plan.abandoned.update({i: CAN_WAIT for c in cps if c.priority == 0 for i in c.sensor_ids
                               if i in plan.abandoned and sortie.sensor(i).alive})
    return plan



def _overflow_inputs(sortie: Scenario, cps: list[CollectionPoint],
                     rates: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sensor on a CP: its node, overflow onset relative to the CP's arrival, and rate."""
    index = {s.id: k for k, s in enumerate(sortie.sensors)}
    full = overflow_onset(np.array([s.data_bytes for s in sortie.sensors]), np.asarray(rates, dtype=float),
                          np.array([s.buffer_bytes for s in sortie.sensors]))
    node_of, onset, rate_of = [], [], []
    for v, c in enumerate(cps):
        done = 0.0
        for i in c.sensor_ids:
            done += sortie.hover.hello_s + sortie.sensor(i).data_bytes / sortie.hover.link_rate_Bps
            node_of.append(v)
            onset.append(full[index[i]] - done)
            rate_of.append(rates[index[i]])
    return np.array(node_of, dtype=int), np.array(onset), np.array(rate_of)
