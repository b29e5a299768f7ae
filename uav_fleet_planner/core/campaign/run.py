"""A campaign: sortie after sortie over the horizon, the network evolving in between.

Sortie 0 takes off from the UAVs' starts at time 0; each later one from the dock once every UAV
of the previous sortie has landed and recharged for ``recharge_s``. A UAV with an empty route
stays on the ground. Sorties launch while their launch is before ``horizon_s``; everything is
accounted on ``[0, horizon_s]`` (a read planned after the horizon does not happen). The state is
sampled every ``sample_s`` for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..scenario import Scenario
from .network import NetworkState, SensorModel, grow, read
from .settings import CampaignSettings, Method
from .sortie import CollectionPointCache, Sortie, method_prizes, plan_sortie, sortie_scenario

#: Seconds between two samples of the state (heat map, loss curve).
SAMPLE_S = 300.0


@dataclass(frozen=True)
class CampaignMetrics:
    """What a campaign achieved over its horizon (bytes, seconds)."""

    sorties: int
    bytes_collected: float
    bytes_lost: float  # to overflow
    bytes_lost_after_first: float  # to overflow once the first sortie has landed
    overflow_events: int
    bytes_stranded: float  # left in the buffers of sensors that died
    sensors_dead: int  # at the horizon, those dead from the start included
    worst_age_s: float
    mean_age_s: float  # time average over the alive sensors
    flight_time_s: float  # summed over UAVs, take-off to landing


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
                 progress: Callable[[float], None] | None = None) -> CampaignResult:
    """Fly the campaign of ``scenario`` with ``method``; ``progress(t)`` after every sortie."""
    method = Method(method)
    model = SensorModel.from_scenario(scenario, settings)
    state = NetworkState.initial(scenario)
    cache = CollectionPointCache(settings.seed)
    grid = np.arange(0.0, settings.horizon_s + SAMPLE_S / 2, SAMPLE_S)
    samples: list[NetworkState] = []
    sorties: list[Sortie] = []
    index = {s.id: i for i, s in enumerate(scenario.sensors)}
    flight = lost_first = 0.0

    def advance(state: NetworkState, t: float) -> NetworkState:
        while len(samples) < len(grid) and grid[len(samples)] <= t:
            state = grow(model, state, float(grid[len(samples)]))
            samples.append(state)
        return grow(model, state, t)

    launch = 0.0
    while launch < settings.horizon_s:
        state = advance(state, launch)
        sortie = sortie_scenario(scenario, state, from_dock=bool(sorties))
        prizes = method_prizes(method, scenario, sortie, model, state, settings)
        plan = plan_sortie(method, sortie, cache.points(sortie, prizes), settings, len(sorties), launch, model.rate)
        reads = []
        landing = launch
        for u in plan.uavs:
            if u.stops:
                landing = max(landing, launch + u.duration_s)
                flight += u.duration_s
            for stop in u.stops:
                t = stop.arrival_s
                for sid in stop.sensor_ids:
                    s = sortie.sensor(sid)
                    t += sortie.hover.hello_s + s.data_bytes / sortie.hover.link_rate_Bps
                    reads.append((t, index[sid], s.data_bytes))
        for t, i, snapshot in sorted(reads):
            if t > settings.horizon_s:
                break
            state, _ = read(advance(state, t), i, snapshot, launch)
        sorties.append(Sortie(len(sorties), launch, landing, sortie, plan))
        if len(sorties) == 1:
            state = advance(state, min(landing, settings.horizon_s))
            lost_first = float(state.overflow.sum())
        launch = landing + settings.recharge_s
        if progress is not None:
            progress(min(launch, settings.horizon_s))
    state = advance(state, settings.horizon_s)
    fill = np.array([np.where(s.alive, s.level / np.maximum(model.capacity, 1e-300), np.nan) for s in samples])
    return CampaignResult(method, scenario, settings, tuple(sorties), state, grid[:len(samples)], fill,
                          np.array([s.overflow.sum() for s in samples]), _metrics(state, len(sorties), flight, lost_first))


def _metrics(state: NetworkState, sorties: int, flight: float, lost_first: float) -> CampaignMetrics:
    lived = ~state.dead_at_start
    alive_time = state.time_s * lived  # upper bound; the integral counts only the time alive
    mean_age = float(state.age_integral[lived].sum() / alive_time.sum()) if lived.any() else 0.0
    return CampaignMetrics(
        sorties=sorties, bytes_collected=float(state.collected.sum()), bytes_lost=float(state.overflow.sum()),
        bytes_lost_after_first=float(state.overflow.sum()) - lost_first,
        overflow_events=int(state.overflow_events.sum()), bytes_stranded=float(state.stranded.sum()),
        sensors_dead=int((~state.alive).sum()), worst_age_s=float(state.worst_age_s[lived].max(initial=0.0)),
        mean_age_s=mean_age, flight_time_s=flight)
