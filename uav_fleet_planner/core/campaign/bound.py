"""The least any plan can lose to overflow in the first sortie's window (the bound the campaign prints).

Both parts relax the fleet's schedule the same way: UAV ``k`` reads sensor ``j`` no earlier than
its take-off, straight flight to ``j``'s link range and hello (never when it cannot come back on
one battery); between two reads it flies at least the straight line less both link ranges,
says hello and uploads what the buffer held at the read; batteries are not limited otherwise.
A buffer loses its rate from its overflow until its read (or the window's end).

- The *urgent* sensors (the :data:`URGENT` with the most bytes at risk): every order in which
  each UAV could read a subset of them, enumerated exactly, the subsets shared out among the
  UAVs at least loss.
- The others: a buffer overflowing at ``t`` loses its rate unless a UAV read it by ``t``; by
  ``t`` UAV ``k`` has had ``t`` less its take-off and first flight, plus the upload of a read
  still under way, so a linear programme over the share of each buffer each UAV reads by ``t``
  bounds the rate saved. Summed over steps of :data:`STEP_S`, with the set overflowing at a
  step's start and the time available at its end.

The two sets are disjoint and the least of a sum is at least the sum of the leasts, so the sum
of the two is a lower bound on every plan's loss.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix

from ..scenario import Scenario
from .network import NetworkState, SensorModel
from .order import overflow_onset
from .run import first_window_s
from .settings import CampaignSettings

#: Sensors whose reading orders are enumerated exactly.
URGENT = 8
#: Seconds per step of the linear programme's sum.
STEP_S = 20.0


def first_sortie_bound(scenario: Scenario, settings: CampaignSettings, urgent: int = URGENT) -> float:
    """The fewest bytes any plan can lose to overflow in the first sortie's window (see module)."""
    model = SensorModel.from_scenario(scenario, settings)
    state = NetworkState.initial(scenario, max_age=model.max_age)
    end, hover, reach_m = first_window_s(scenario), scenario.hover, scenario.link_range_m
    xy = np.array([(s.x, s.y) for s in scenario.sensors], dtype=float).reshape(-1, 2)
    dock = np.array([scenario.dock_x, scenario.dock_y])
    n, q = model.n, len(scenario.uavs)
    gap_m = np.maximum(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) - 2 * reach_m, 0.0)
    nearest = np.where(np.eye(n, dtype=bool) | ~state.alive[None, :], np.inf, gap_m).min(axis=1, initial=np.inf)
    speed = np.array([u.speed_mps for u in scenario.uavs])
    earliest = np.full((q, n), np.inf)  # the first read instant of sensor j by UAV k
    first = np.full((q, n), np.inf)  # UAV k's take-off and flight to j, less the least flight into j
    for k, u in enumerate(scenario.uavs):
        to = np.maximum(np.hypot(*(xy - (u.start_x, u.start_y)).T) - reach_m, 0.0) / u.speed_mps
        back = np.maximum(np.hypot(*(xy - dock).T) - reach_m, 0.0) / u.speed_mps
        ok = state.alive & (u.t0_s + to + hover.hello_s + state.level / hover.link_rate_Bps + back <= u.budget_s)
        earliest[k] = np.where(ok, u.t0_s / 2 + to + hover.hello_s, np.inf)
        first[k] = np.where(ok, u.t0_s / 2 + to - np.minimum(np.where(np.isfinite(nearest), nearest, 0.0)
                                                             / u.speed_mps, to), np.inf)
    death = model.death_time(state)
    onset = overflow_onset(state.level, model.rate, model.capacity)
    at_risk = model.rate * np.maximum(end - np.maximum(onset, earliest.min(axis=0, initial=np.inf)), 0.0)
    steady = state.alive & (death > end) & (onset < end) & np.isfinite(earliest).any(axis=0)
    chosen = [int(j) for j in np.argsort(-np.where(steady, at_risk, -1.0), kind="stable")[:urgent] if steady[j]]
    lost = _urgent_loss(chosen, model, state, earliest, gap_m / speed[:, None, None], hover.hello_s,
                        hover.link_rate_Bps, onset, end)
    rest = np.ones(n, dtype=bool)
    rest[chosen] = False
    upload = model.level_at(state, end) / hover.link_rate_Bps  # the most a read in the window uploads
    work = np.where(np.isfinite(nearest), nearest, 0.0)[None, :] / speed[:, None] + hover.hello_s + upload[None, :]
    edges = np.append(np.arange(0.0, end, STEP_S), end)
    for a, b in zip(edges[:-1], edges[1:]):
        spill = np.flatnonzero(rest & state.alive & (onset <= a) & (death > b))
        lost += (float(model.rate[spill].sum()) - _rate_read_by(b, spill, model.rate, earliest, first, work,
                                                                upload)) * (b - a)
    return lost


def _urgent_loss(chosen: list[int], model: SensorModel, state: NetworkState, earliest: np.ndarray,
                 gap_s: np.ndarray, hello_s: float, link_Bps: float, onset: np.ndarray, end: float) -> float:
    """The least overflow of the sensors ``chosen`` (alive through the window) over every way the
    UAVs could read them (``gap_s[k]``: UAV ``k``'s least flight between two reads)."""
    m = len(chosen)
    never = [float(model.rate[j] * max(end - onset[j], 0.0)) for j in chosen]
    best = {0: 0.0}  # subset of chosen (bit mask) read by the UAVs so far -> least change to the loss
    for k in range(len(earliest)):
        own: dict[int, float] = {}

        def visit(mask: int, last: int, t: float, change: float) -> None:
            if change < own.get(mask, np.inf):
                own[mask] = change
            for i, j in enumerate(chosen):
                if mask >> i & 1:
                    continue
                u = earliest[k, j] if last < 0 else t + gap_s[k, last, j] + hello_s
                if u >= end:
                    continue
                level = min(model.capacity[j], state.level[j] + model.rate[j] * u)
                visit(mask | 1 << i, j, u + level / link_Bps,
                      change + float(model.rate[j] * max(u - onset[j], 0.0)) - never[i])

        visit(0, -1, 0.0, 0.0)
        merged: dict[int, float] = {}
        for done, c in best.items():
            for mask, d in own.items():
                if not done & mask and c + d < merged.get(done | mask, np.inf):
                    merged[done | mask] = c + d
        best = merged
    return sum(never) + min(best.values(), default=0.0) if m else 0.0


def _rate_read_by(t: float, spill: np.ndarray, rate: np.ndarray, earliest: np.ndarray, first: np.ndarray,
                  work: np.ndarray, upload: np.ndarray) -> float:
    """The most data rate of the buffers ``spill`` the UAVs can have read by ``t`` (the linear programme)."""
    allowed = earliest[:, spill] <= t  # (q, m)
    if not allowed.any():
        return 0.0
    q, m = allowed.shape
    ks, js = np.nonzero(allowed)
    room = np.array([t - first[k][earliest[k] <= t].min(initial=np.inf) + upload[spill][allowed[k]].max(initial=0.0)
                     for k in range(q)])
    room = np.where(np.isfinite(room), np.maximum(room, 0.0), 0.0)
    v = len(ks)
    a_ub = coo_matrix((np.concatenate([work[ks, spill[js]], np.ones(v)]),
                       (np.concatenate([ks, q + js]), np.tile(np.arange(v), 2))), shape=(q + m, v))
    result = linprog(-rate[spill[js]], A_ub=a_ub, b_ub=np.concatenate([room, np.ones(m)]), bounds=(0.0, 1.0),
                     method="highs")
    return float(-result.fun) if result.status == 0 else float(rate[spill[np.unique(js)]].sum())
