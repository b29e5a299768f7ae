"""A sensor network that lives in time: buffers fill, overflow and are read; batteries drain.

Sensor ``i`` produces data at ``rate[i]`` bytes/s into a buffer of ``capacity[i]`` bytes, so
between reads its level is ``min(capacity, level + rate * (t - t0))``; bytes beyond the
capacity are lost to overflow (the buffer refuses the newest, keeping the oldest), and each
time a buffer starts refusing data is one overflow event. Its residual energy falls by
``drain[i]`` per second; at zero the sensor is dead: it stops producing and answering, and the
bytes left in its buffer are stranded. A sensor whose energy is already zero at the start is
dead from the start.

A read at time ``t`` uploads what is in the buffer at ``t`` and empties it; data produced after
``t`` waits for the next read. The *data age* of a sensor (its age of information) at ``t`` is
``t`` minus the time of its latest read (before any read: ``last_read_s`` plus the time
elapsed). A sensor whose data age passes its ``max_age`` is *stale* until its next read; each
time it becomes stale is one age violation (a sensor already past it at the start counts once).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..scenario import Scenario
from .settings import CampaignSettings


@dataclass(frozen=True, eq=False)
class SensorModel:
    """The time behaviour of every sensor of a scenario, in scenario order."""

    ids: np.ndarray  # (n,) sensor ids
    capacity: np.ndarray  # (n,) buffer bytes
    rate: np.ndarray  # (n,) bytes produced per second
    drain: np.ndarray  # (n,) residual energy used per second
    max_age: np.ndarray  # (n,) longest data age allowed (s)

    @classmethod
    def from_scenario(cls, scenario: Scenario, settings: CampaignSettings) -> SensorModel:
        """Rates and drains from each sensor's own fields, else the campaign defaults."""
        s = scenario.sensors
        rate = [x.data_rate_Bps if x.data_rate_Bps is not None
                else x.buffer_bytes / (settings.fill_cycles * x.read_cycle_s) for x in s]
        drain = [(x.energy_drain_per_h if x.energy_drain_per_h is not None else settings.energy_drain_per_h) / 3600.0
                 for x in s]
        max_age = [x.max_age_s if x.max_age_s is not None else settings.max_age_cycles * x.read_cycle_s for x in s]
        return cls(np.array([x.id for x in s], dtype=int), np.array([x.buffer_bytes for x in s], dtype=float),
                   np.array(rate, dtype=float), np.array(drain, dtype=float), np.array(max_age, dtype=float))

    def death_time(self, state: NetworkState) -> np.ndarray:
        """(n,) when each sensor's battery runs out (inf: never; past for a dead one)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.drain > 0, state.time_s + state.energy / self.drain, np.inf)

    def level_at(self, state: NetworkState, t: np.ndarray | float) -> np.ndarray:
        """(n,) the buffer levels at ``t >= state.time_s`` if nobody reads them (0 once dead)."""
        death = self.death_time(state)
        t = np.broadcast_to(np.asarray(t, dtype=float), (self.n,))
        raw = state.level + self.rate * np.maximum(np.minimum(t, death) - state.time_s, 0.0)
        return np.where(state.alive & (death > t), np.minimum(raw, self.capacity), 0.0)

    @property
    def n(self) -> int:
        """Number of sensors."""
        return len(self.ids)


@dataclass(frozen=True, eq=False)
class NetworkState:
    """Every sensor at ``time_s``, and what it has produced, lost and delivered so far."""

    time_s: float
    level: np.ndarray  # (n,) bytes in the buffer
    energy: np.ndarray  # (n,) residual energy, 0..1
    alive: np.ndarray  # (n,) bool
    fresh_s: np.ndarray  # (n,) time of the latest read (production time of the newest data delivered)
    spilling: np.ndarray  # (n,) bool: the buffer is full and refusing data
    overflow: np.ndarray  # (n,) bytes lost to overflow
    overflow_events: np.ndarray  # (n,) times the buffer started refusing data
    stranded: np.ndarray  # (n,) bytes left in the buffer when the sensor died
    collected: np.ndarray  # (n,) bytes delivered to UAVs
    age_integral: np.ndarray  # (n,) integral of the data age over the time alive (s^2)
    worst_age_s: np.ndarray  # (n,) largest data age while alive
    dead_at_start: np.ndarray  # (n,) bool
    stale: np.ndarray  # (n,) bool: the data age is past max_age
    age_violations: np.ndarray  # (n,) times the sensor became stale

    @classmethod
    def initial(cls, scenario: Scenario, time_s: float = 0.0, max_age: np.ndarray | None = None) -> NetworkState:
        """The state the scenario describes, at ``time_s``; sensors older than ``max_age`` are stale."""
        s = scenario.sensors
        energy = np.array([x.residual_energy for x in s], dtype=float)
        alive = np.array([x.alive for x in s], dtype=bool) & (energy > 0)
        fresh = time_s - np.array([x.last_read_s for x in s], dtype=float)
        zeros = np.zeros(len(s))
        stale = alive & (time_s - fresh > (np.inf if max_age is None else max_age))
        return cls(time_s, np.array([x.data_bytes for x in s], dtype=float), energy, alive, fresh,
                   np.zeros(len(s), dtype=bool), zeros, np.zeros(len(s), dtype=int), zeros, zeros,
                   zeros, np.where(alive, time_s - fresh, 0.0), ~alive, stale, stale.astype(int))


def grow(model: SensorModel, state: NetworkState, t: float) -> NetworkState:
    """The state at ``t >= state.time_s`` with no read in between: buffers fill and overflow,
    batteries drain and sensors that run out die."""
    t0 = state.time_s
    if t < t0:
        raise ValueError(f"cannot go back in time from {t0:g} s to {t:g} s")
    with np.errstate(divide="ignore", invalid="ignore"):
        death = np.where(model.drain > 0, t0 + state.energy / model.drain, np.inf)
    end = np.where(state.alive, np.minimum(t, death), t0)
    span = end - t0
    raw = state.level + model.rate * span
    level = np.minimum(raw, model.capacity)
    spill = raw - level > 0
    started = spill & ~state.spilling
    dies = state.alive & (death <= t)
    age_end = end - state.fresh_s
    goes_stale = state.alive & ~state.stale & (age_end > model.max_age)
    return replace(
        state, time_s=float(t), level=level, energy=np.maximum(state.energy - model.drain * (t - t0), 0.0),
        alive=state.alive & ~dies, spilling=(state.spilling | spill) & ~dies, overflow=state.overflow + (raw - level),
        overflow_events=state.overflow_events + started, stranded=state.stranded + np.where(dies, level, 0.0),
        age_integral=state.age_integral + np.where(state.alive, span * ((t0 + end) / 2 - state.fresh_s), 0.0),
        worst_age_s=np.where(state.alive, np.maximum(state.worst_age_s, age_end), state.worst_age_s),
        stale=state.stale | goes_stale, age_violations=state.age_violations + goes_stale,
    )


def read(state: NetworkState, index: int, bytes_read: float | None = None) -> tuple[NetworkState, float]:
    """Sensor ``index`` uploads its buffer at ``state.time_s`` (at most ``bytes_read``, what a UAV
    reported, when given); returns the new state and the bytes delivered (0 when it is dead)."""
    if not state.alive[index]:
        return state, 0.0
    take = float(state.level[index] if bytes_read is None else min(state.level[index], max(bytes_read, 0.0)))
    level, collected, fresh = state.level.copy(), state.collected.copy(), state.fresh_s.copy()
    spilling, stale = state.spilling.copy(), state.stale.copy()
    level[index] -= take
    collected[index] += take
    fresh[index] = state.time_s
    spilling[index] = spilling[index] and take == 0.0
    stale[index] = False
    return replace(state, level=level, collected=collected, fresh_s=fresh, spilling=spilling, stale=stale), take
