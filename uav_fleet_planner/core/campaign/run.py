"""A campaign: sortie after sortie over the horizon, the network evolving in between.

Sortie 0 takes off from the UAVs' starts at time 0; each later one from the dock once every UAV
of the previous sortie has landed and recharged for ``recharge_s``. A UAV with an empty route
stays on the ground. Sorties launch while their launch is before ``horizon_s``; everything is
accounted on ``[0, horizon_s]`` (a read planned after the horizon does not happen). Each read
uploads the buffer as it is at its planned time (:mod:`.sortie`). The state is sampled every
:data:`SAMPLE_S` for the figures.

The *first sortie* is judged apart: a buffer already full, or about to be, at the start loses
data before any UAV can get there, whatever the method. Its window ends one battery (the longest
UAV budget) after the first launch, when every UAV of every method has landed;
:func:`.bound.first_sortie_bound` is the least any plan can lose in it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..pipeline import build_problem
from ..scenario import Scenario
from .network import NetworkState, SensorModel, grow, read
from .settings import CampaignSettings, Method
from .sortie import (CollectionPointCache, Router, Sortie, SortieInputs, expected_bytes, method_prizes, plan_sortie,
                     sortie_scenario)

#: Seconds between two samples of the state (heat map, loss curve).
SAMPLE_S = 300.0


@dataclass(frozen=True)
class CampaignMetrics:
    """What a campaign achieved over its horizon (bytes, seconds)."""

    sorties: int
    bytes_collected: float
    bytes_lost: float  # to overflow
    bytes_lost_first: float  # to overflow within the first sortie's window
    overflow_events: int
    bytes_stranded: float  # left in the buffers of sensors that died
    age_violations: int  # times a sensor's data grew older than its max_age
    sensors_stale: int  # sensors with at least one age violation
    sensors_dead: int  # at the horizon, those dead from the start included
    worst_age_s: float
    mean_age_s: float  # time average over the alive sensors
    flight_time_s: float  # summed over UAVs, take-off to landing
    planning_s: float = field(compare=False)  # wall-clock time spent planning the sorties (not compared)

    @property
    def bytes_lost_after_first(self) -> float:
        """Lost to overflow after the first sortie's window."""
        return self.bytes_lost - self.bytes_lost_first

    @property
    def total_loss(self) -> float:
        """Overflow plus stranded bytes."""
        return self.bytes_lost + self.bytes_stranded


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """The sorties flown, the final state, samples of the state and the metrics."""

    method: Method
    scenario: Scenario
    settings: CampaignSettings
    sorties: tuple[Sortie, ...]
    final: NetworkState
    sample_times_s: np.ndarray  # (m,)
    sample_fill: np.ndarray  # (m, n) buffer level / capacity, NaN once dead
    sample_lost: np.ndarray  # (m,) bytes lost to overflow so far
    metrics: CampaignMetrics


def run_campaign(scenario: Scenario, settings: CampaignSettings, method: Method | str,
                 progress: Callable[[float], None] | None = None, router: Router | None = None) -> CampaignResult:
    """Fly the campaign of ``scenario`` with ``method`` (``router``: the PyVRP method's);
    ``progress(t)`` after every sortie."""
    method = Method(method)
    model = SensorModel.from_scenario(scenario, settings)
    state = NetworkState.initial(scenario, max_age=model.max_age)
    cache = CollectionPointCache(settings.seed)
    grid = np.arange(0.0, settings.horizon_s + SAMPLE_S / 2, SAMPLE_S)
    samples: list[NetworkState] = []
    sorties: list[Sortie] = []
    flight = planning = 0.0
    first_end = min(first_window_s(scenario), settings.horizon_s)
    lost_first = None

    def advance(state: NetworkState, t: float) -> NetworkState:
        nonlocal lost_first
        while True:
            sample = float(grid[len(samples)]) if len(samples) < len(grid) else np.inf
            step = min(sample, first_end if lost_first is None else np.inf)
            if step > t:
                return grow(model, state, t)
            state = grow(model, state, step)
            if step == sample:
                samples.append(state)
            if lost_first is None and step == first_end:
                lost_first = float(state.overflow.sum())

    launch = 0.0
    while launch < settings.horizon_s:
        state = advance(state, launch)
        started = time.perf_counter()
        sortie = sortie_scenario(scenario, state, from_dock=bool(sorties))
        prizes = method_prizes(method, scenario, sortie, model, state, settings)
        cps = cache.points(sortie, prizes, expected_bytes(scenario, model, state, settings))
        inputs = SortieInputs(sortie, cps, build_problem(sortie, cps), model, state, settings, launch,
                              settings.seed + len(sorties))
        plan, reads = plan_sortie(method, inputs, len(sorties), router=router)
        took = time.perf_counter() - started
        planning += took
        landing = launch
        for u in plan.uavs:
            if u.stops:
                landing = max(landing, launch + u.duration_s)
                flight += u.duration_s
        for r in reads:
            if r.time_s > settings.horizon_s:
                break
            state, _ = read(advance(state, r.time_s), r.index)
        sorties.append(Sortie(len(sorties), launch, landing, sortie, plan, tuple(reads), took))
        launch = landing + settings.recharge_s
        if progress is not None:
            progress(min(launch, settings.horizon_s))
    state = advance(state, settings.horizon_s)
    fill = np.array([np.where(s.alive, s.level / np.maximum(model.capacity, 1e-300), np.nan) for s in samples])
    return CampaignResult(method, scenario, settings, tuple(sorties), state, grid[:len(samples)], fill,
                          np.array([s.overflow.sum() for s in samples]),
                          _metrics(state, len(sorties), flight, lost_first or 0.0, planning))


def first_window_s(scenario: Scenario) -> float:
    """When the first sortie's window ends: the longest UAV budget after the first launch."""
    return max((u.budget_s for u in scenario.uavs), default=0.0)


def _metrics(state: NetworkState, sorties: int, flight: float, lost_first: float, planning: float) -> CampaignMetrics:
    lived = ~state.dead_at_start
    alive_time = state.time_s * lived  # upper bound; the integral counts only the time alive
    mean_age = float(state.age_integral[lived].sum() / alive_time.sum()) if lived.any() else 0.0
    return CampaignMetrics(
        sorties=sorties, bytes_collected=float(state.collected.sum()), bytes_lost=float(state.overflow.sum()),
        bytes_lost_first=lost_first, overflow_events=int(state.overflow_events.sum()),
        bytes_stranded=float(state.stranded.sum()), age_violations=int(state.age_violations.sum()),
        sensors_stale=int((state.age_violations > 0).sum()),
        sensors_dead=int((~state.alive).sum()), worst_age_s=float(state.worst_age_s[lived].max(initial=0.0)),
        mean_age_s=mean_age, flight_time_s=flight, planning_s=planning)


#: Why a sensor's data grew older than its max_age.
STALE_AT_START = "already older than its max_age_s at the start"
STALE_OUT_OF_REACH = "out of reach: no UAV can fly from the dock, read it and come back on one battery"
STALE_CYCLE = "max_age_s {max_age:.0f} s is shorter than the campaign's sortie cycle ({cycle:.0f} s)"
STALE_FLEET = "fleet short: the sorties' battery went to buffers that would have lost data"


def stale_sensors(result: CampaignResult) -> dict[int, str]:
    """Sensor id -> why it had an age violation, for every sensor of the campaign that had one."""
    return stale_reasons(result.scenario, result.settings, result.final, len(result.sorties))


def stale_reasons(scenario: Scenario, settings: CampaignSettings, final: NetworkState,
                  sorties: int) -> dict[int, str]:
    """Sensor id -> why it had an age violation by ``final``, after ``sorties`` sorties."""
    model = SensorModel.from_scenario(scenario, settings)
    at_start = NetworkState.initial(scenario, max_age=model.max_age).stale
    cycle = final.time_s / max(sorties, 1)
    out: dict[int, str] = {}
    for i, s in enumerate(scenario.sensors):
        if final.age_violations[i] == 0:
            continue
        fly = max(np.hypot(s.x - scenario.dock_x, s.y - scenario.dock_y) - scenario.link_range_m, 0.0)
        reach = any(u.t0_s + 2 * fly / u.speed_mps + scenario.hover.hello_s <= u.budget_s for u in scenario.uavs)
        if at_start[i] and final.age_violations[i] == 1:
            out[s.id] = STALE_AT_START
        elif not reach:
            out[s.id] = STALE_OUT_OF_REACH
        elif model.max_age[i] < cycle:
            out[s.id] = STALE_CYCLE.format(max_age=model.max_age[i], cycle=cycle)
        else:
            out[s.id] = STALE_FLEET
    return out
