"""The least any plan can lose to overflow in the first sortie's window (the bound the campaign prints).

A time-indexed relaxation of every UAV's schedule, solved as a linear programme. Why it is a
lower bound: take any plan. UAV ``k`` leaves the ground ``t0_s / 2`` after the launch, flies to
its stops and at each reads its sensors one after another, a hello and then the upload of what
the buffer holds at that moment. Call ``r`` a read's instant (the end of its hello) and give UAV
``k``'s read of sensor ``j`` the *span* ``[r - hello - g_kj, r + U_j(r))``, where ``g_kj`` is
the least flight from the link range of another sensor that overflows in the window (a
*spilling* sensor) to ``j``'s (from ``k``'s start when there is none), and ``U_j(r)`` the bytes
in ``j``'s buffer at ``r`` over the link rate (nondecreasing in ``r``). Keep of each plan only
the first read of each spilling sensor. When UAV ``k`` makes two kept reads, ``i`` and later
``j``, whatever it reads in between, it uploads ``i`` and then flies from where it read ``i``
(within ``i``'s link range) to where it reads ``j``, a path at least as long as the straight
line between those points, and says hello to ``j``: the two spans do not overlap; before its
first kept read there is no span. So every instant lies in at most one span of each UAV. A read
also comes no earlier than the take-off, the straight flight to ``j``'s link range and the
hello, and leaves the upload, the straight flight back from that range to the dock and the
landing within the UAV's budget. Buffer ``j`` loses ``rate_j * (min(r, death_j, end) -
onset_j)+`` before its first read ``r`` in the window (its loss if never read, ``never_j``,
otherwise); reads of other sensors and later reads of ``j`` only add spans.

Cut time into bins of :data:`STEP_S`. A read in bin ``[lo, hi)`` loses at least its loss at
``lo``, and its span holds every grid instant in ``[hi - hello - g_kj, lo + U_j(lo))``. Setting
``x[k, j, b] = 1`` for each UAV's first read of each overflowing sensor, in its bin, therefore
gives a 0/1 point with every sensor at most once and every grid instant of each UAV in at most
one span; the plan loses at least ``sum never_j`` plus the savings ``(loss at lo) - never_j``
of that point, and so at least the same with the linear programme's least savings over all
such points with ``0 <= x <= 1``. What the relaxation gives away: the flight between two reads
beyond the nearest spilling sensor's (the UAV's path is not followed), reads of sensors that do
not overflow, overflow after a first read, up to a bin at each end of a span, and fractional
reads.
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

#: Seconds per bin of the time-indexed relaxation (the bound's resolution).
STEP_S = 10.0


def first_sortie_bound(scenario: Scenario, settings: CampaignSettings, step_s: float = STEP_S) -> float:
    """The fewest bytes any plan can lose to overflow in the first sortie's window (see module)."""
    model = SensorModel.from_scenario(scenario, settings)
    state = NetworkState.initial(scenario, max_age=model.max_age)
    end, hover, reach_m = first_window_s(scenario), scenario.hover, scenario.link_range_m
    xy = np.array([(s.x, s.y) for s in scenario.sensors], dtype=float).reshape(-1, 2)
    dock = np.array([scenario.dock_x, scenario.dock_y])
    death = model.death_time(state)
    onset = overflow_onset(state.level, model.rate, model.capacity)
    never = model.rate * np.maximum(np.minimum(death, end) - onset, 0.0)
    spill = np.flatnonzero(state.alive & (never > 0))
    gap_m = np.maximum(np.hypot(*(xy[:, None, :] - xy[None, spill, :]).transpose(2, 0, 1)) - 2 * reach_m, 0.0)
    nearest = np.where(np.arange(model.n)[:, None] == spill[None, :], np.inf, gap_m).min(axis=1, initial=np.inf)
    points = int(np.ceil(max((u.budget_s for u in scenario.uavs), default=0.0) / step_s)) + 1
    rows, cols, saving = [], [], []
    alone = np.zeros(len(spill))  # each sensor's best read, the UAVs' time not shared
    for k, u in enumerate(scenario.uavs):
        to = np.maximum(np.hypot(*(xy - (u.start_x, u.start_y)).T) - reach_m, 0.0) / u.speed_mps
        back = np.maximum(np.hypot(*(xy - dock).T) - reach_m, 0.0) / u.speed_mps
        flight_in = np.where(np.isfinite(nearest), nearest / u.speed_mps, to)  # from the previous kept read
        for row, j in enumerate(spill):
            first = u.t0_s / 2 + to[j] + hover.hello_s
            lo = np.maximum(np.arange(np.floor(first / step_s), np.ceil(end / step_s)) * step_s, first)
            upload = np.minimum(model.capacity[j], state.level[j] + model.rate[j] * lo) / hover.link_rate_Bps
            gain = model.rate[j] * np.maximum(np.minimum(lo, death[j]) - onset[j], 0.0) - never[j]
            ok = (lo < min(end, death[j])) & (lo + upload + back[j] + u.t0_s / 2 <= u.budget_s) & (gain < 0)
            hi = (np.floor(lo / step_s) + 1) * step_s
            c0 = np.maximum(np.ceil((hi - hover.hello_s - flight_in[j]) / step_s), 0).astype(int)
            c1 = np.minimum(np.ceil((lo + upload) / step_s), points).astype(int)
            alone[row] = min(alone[row], gain[ok].min(initial=0.0))
            for a, b, g in zip(c0[ok], c1[ok], gain[ok]):
                v = len(saving)
                rows += [k * points + c for c in range(a, b)] + [len(scenario.uavs) * points + row]
                cols += [v] * (b - a + 1)
                saving.append(g)
    if not saving:
        return float(never.sum())
    shape = (len(scenario.uavs) * points + len(spill), len(saving))
    a_ub = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=shape).tocsr()
    result = linprog(np.array(saving) / 1e6, A_ub=a_ub, b_ub=np.ones(shape[0]), bounds=(0.0, 1.0), method="highs")
    least = result.fun * 1e6 if result.status == 0 else alone.sum()  # a failed solve: the looser relaxation
    return float(never.sum() + least)
