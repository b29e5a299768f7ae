"""The look-ahead campaign planner: prize each sensor by the bytes that waiting would lose.

The nearest kin is periodic / inventory routing (a vendor refills customers' tanks before they
run dry, choosing each day whom to serve given the days to come). Here a buffer is a tank that
must be *emptied* before it overflows, and the fleet's sorties are the days. At the launch
``t`` of a sortie the planner knows, for every sensor, its buffer level ``L``, rate ``r``,
capacity ``B`` and death time ``d`` (its energy over its drain), and it predicts the launches of
the next sorties as ``t + j * P`` with the period ``P`` = the longest UAV budget + the recharge
time (a sortie's UAVs use nearly all of their battery). A sortie reads a sensor at about
``launch + a``, where ``a`` = the earliest arrival from the dock (take-off plus the straight
flight) or ``arrival_fraction`` of the budget, whichever is later.

For ``j = 1 .. lookahead_sorties`` let ``v_j`` be the bytes lost by ``T_j = t + j * P + a``
(overflow, plus the whole buffer if the sensor dies before ``T_j``) when the sensor is next read
at ``T_j``, minus those lost when it is read now and again at ``T_j``. ``v_1`` is what skipping
it in this sortie costs if the next sortie reads it; ``v_j - v_(j-1)`` is what a further
deferral adds, which only matters if the next sorties are too busy to read it, so it is weighed
by ``discount ** (j - 1)``. The prize is

    prize = sum_j discount^(j-1) * (v_j - v_(j-1))

so a sensor that can safely wait gets nothing from the search. The prizes go to the same
orienteering search as the one-sortie planner, whose objective takes the prize first and the
travel time second, with the hovers of the bytes predicted at the reads, so a sortie spends its
battery where waiting would lose most bytes per second of flight. A sensor that dies before any
UAV of this sortie can reach it gets no prize.

A sensor whose data would grow older than its ``max_age`` by the next sortie's read, and that
a read now keeps fresh, gets its buffer's capacity on top (an age violation is priced as a full
buffer lost).

The search orders each route for the shortest flight and does not see time; the second step
(:mod:`.order`) reorders the stops, and moves them between UAVs, so that each buffer is read
before it starts to overflow, and a dying sensor just before it dies, where the budgets allow,
with a small reward per read for old data (the oldest read first, and a sensor that can wait
read where a UAV has room, when no bytes are at stake); then the battery the sortie leaves idle
reads the sensors with the oldest data, where that loses nothing and does not delay the landing.
"""

from __future__ import annotations

import numpy as np

from ..scenario import Scenario
from .network import NetworkState, SensorModel
from .settings import CampaignSettings


def read_offset(scenario: Scenario, settings: CampaignSettings, dock_xy: tuple[float, float]
                ) -> tuple[np.ndarray, np.ndarray]:
    """(n,) per sensor, seconds after a launch: the earliest read (take-off and the straight
    flight from ``dock_xy`` of the UAV with the longest budget) and the expected read (the
    earliest or ``arrival_fraction`` of that budget, whichever is later)."""
    uav = max(scenario.uavs, key=lambda u: u.budget_s)
    xy = np.array([(s.x, s.y) for s in scenario.sensors]).reshape(-1, 2)
    earliest = uav.t0_s / 2 + np.hypot(*(xy - np.asarray(dock_xy)).T) / uav.speed_mps
    return earliest, np.maximum(earliest, settings.arrival_fraction * uav.budget_s)


def lost_by(model: SensorModel, level: np.ndarray, death: np.ndarray, t_from: np.ndarray,
            t_to: np.ndarray) -> np.ndarray:
    """(n,) bytes lost between ``t_from`` and ``t_to`` from buffers at ``level`` that nobody reads:
    the overflow, and the whole buffer when the sensor dies before ``t_to``."""
    end = np.minimum(t_to, death)
    raw = level + model.rate * np.maximum(end - t_from, 0.0)
    return np.maximum(raw - model.capacity, 0.0) + np.where(death <= t_to, np.minimum(raw, model.capacity), 0.0)


def lookahead_prizes(scenario: Scenario, model: SensorModel, state: NetworkState, settings: CampaignSettings,
                     dock_xy: tuple[float, float]) -> np.ndarray:
    """(n,) prize of reading each sensor in the sortie launched at ``state.time_s`` (see module)."""
    t, period, offset, death, now, reach, before = _deferral(scenario, model, state, settings, dock_xy)
    prize = np.zeros(model.n)
    previous = np.zeros(model.n)
    for j in range(1, settings.lookahead_sorties + 1):
        horizon = t + j * period + offset
        defer = lost_by(model, state.level, death, np.full(model.n, t), horizon)
        read_now = lost_by(model, np.zeros(model.n), death, now, horizon) + before  # the read empties the buffer
        v = np.maximum(defer - read_now, 0.0)
        prize += settings.discount ** (j - 1) * np.maximum(v - previous, 0.0)
        previous = np.maximum(previous, v)
    next_read = t + period + offset
    stale = ~state.stale & (next_read - state.fresh_s > model.max_age) & (next_read - now <= model.max_age)
    prize += np.where(stale, model.capacity, 0.0)
    return np.where(reach, prize, 0.0)


def loss_either_way(scenario: Scenario, model: SensorModel, state: NetworkState, settings: CampaignSettings,
                    dock_xy: tuple[float, float]) -> np.ndarray:
    """(n,) bytes each sensor loses by the next sortie's expected read whether this sortie reads it
    (at its expected read) or not; the prize plus this is what skipping it loses by then."""
    t, period, offset, death, now, reach, before = _deferral(scenario, model, state, settings, dock_xy)
    horizon = t + period + offset
    defer = lost_by(model, state.level, death, np.full(model.n, t), horizon)
    read_now = lost_by(model, np.zeros(model.n), death, now, horizon) + before
    return np.where(reach, np.minimum(defer, read_now), 0.0)


def _deferral(scenario: Scenario, model: SensorModel, state: NetworkState, settings: CampaignSettings,
              dock_xy: tuple[float, float]) -> tuple:
    """The launch, the sortie period, the expected read's offset, the deaths, the expected read,
    which sensors a UAV can reach alive, and the bytes lost before a read now."""
    t = state.time_s
    uav = max(scenario.uavs, key=lambda u: u.budget_s)
    earliest, offset = read_offset(scenario, settings, dock_xy)
    death = model.death_time(state)
    now = t + offset
    produced = state.level + model.rate * np.maximum(np.minimum(now, death) - t, 0.0)
    return (t, uav.budget_s + settings.recharge_s, offset, death, now, state.alive & (death > t + earliest),
            np.maximum(produced - model.capacity, 0.0))
