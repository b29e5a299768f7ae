"""The campaign's strong peer: each sortie as a prize-collecting VRP with time windows, by PyVRP.

The model an engineer would write for a sortie launched at ``t`` (times relative to ``t``):
every collection point is an optional client whose prize is, summed over its sensors, the bytes
lost if it is read in the next sortie instead of now (overflow until then, and the whole buffer
if the sensor dies first), plus :data:`WAIT_SHARE` of the bytes waiting in it (a tie-break that
reads full buffers first); the prizes are scaled, as in the planner's peer (:mod:`.peers`), so
that the flight time only breaks ties between equal prizes. A collection point with a buffer
that overflows within the sortie gets, besides, one copy per deadline ``600 s, 1200 s, …``
before the end of the longest budget, with that deadline as its time window and the prize of
being read by then (the overflow before the deadline is not avoided); the copies and the plain
client form one client group with ``required=False``, so at most one of them is read. The same
UAVs, budgets, speeds, take-off time and hover model as the other methods (the hovers predicted
at the expected read times); :attr:`CampaignSettings.pyvrp_iterations` iterations a sortie,
seed ``settings.seed + sortie``.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..core.campaign.lookahead import lost_by
from ..core.campaign.sortie import SortieInputs, read_offset
from ..core.problem import Problem, Routes
from .peers import PYVRP_COST_TICKS, TIME_TICKS, IntegerData, pyvrp_api, pyvrp_fleet, pyvrp_routes

#: Seconds between the deadlines of a collection point's copies.
DEADLINE_STEP_S = 600.0
#: Share of the bytes waiting that counts as prize when nothing would be lost (a tie-break).
WAIT_SHARE = 0.01
#: Prizes below this many bytes do not set the prize scale (they may round to nothing).
MIN_PRIZE_BYTES = 100.0


def pyvrp_router(inputs: SortieInputs) -> Routes:
    """The sortie's routes by PyVRP on the model of this module."""
    Model, MaxIterations = pyvrp_api("MaxIterations")
    sortie, cps, problem, model, state, settings = (inputs.sortie, inputs.cps, inputs.problem, inputs.model,
                                                    inputs.state, inputs.settings)
    t = state.time_s
    uav = max(sortie.uavs, key=lambda u: u.budget_s)
    takeoff = max(u.t0_s for u in sortie.uavs) / 2
    _, offset = read_offset(sortie, settings, (sortie.dock_x, sortie.dock_y))
    death = model.death_time(state)
    later = t + uav.budget_s + settings.recharge_s + offset  # the next sortie's expected read
    index = {s.id: k for k, s in enumerate(sortie.sensors)}
    deferred = lost_by(model, state.level, death, np.full(model.n, t), later)

    def avoided(x: float) -> np.ndarray:
        """(n,) bytes saved by a read ``x`` s after the launch instead of in the next sortie."""
        at = np.full(model.n, t + x)
        before = lost_by(model, state.level, death, np.full(model.n, t), at)
        after = lost_by(model, np.zeros(model.n), death, at, later)
        return np.maximum(deferred - before - after, 0.0)

    deadlines = np.arange(DEADLINE_STEP_S, uav.budget_s, DEADLINE_STEP_S)
    saved = {float(d): avoided(float(d)) for d in deadlines}
    plain = avoided(uav.budget_s)
    nodes: list[tuple[int, float, float | None]] = []  # (cp, prize in bytes, deadline after the launch)
    for v, c in enumerate(cps):
        members = [index[i] for i in c.sensor_ids if state.alive[index[i]]]
        if not members:
            continue
        tie = WAIT_SHARE * float(state.level[members].sum())
        nodes.append((v, float(plain[members].sum()) + tie, None))
        onset = (model.capacity[members] - state.level[members]) / np.maximum(model.rate[members], 1e-300)
        if onset.min() < uav.budget_s:
            nodes += [(v, float(saved[d][members].sum()) + tie, d) for d in saved]
    if not nodes:
        return [[] for _ in range(problem.q)]
    used = sorted({v for v, _, _ in nodes})
    where = {v: j for j, v in enumerate(used)}
    sub = Problem(xy=problem.xy[used], prize=np.ones(len(used)), service=problem.service[used],
                  start_xy=problem.start_xy, end_xy=problem.end_xy, speed=problem.speed, budget=problem.budget,
                  fixed_time=problem.fixed_time, name=problem.name)
    data = IntegerData.from_problem(sub, PYVRP_COST_TICKS)
    ticks = TIME_TICKS / max(float(problem.budget.max()), 1e-9)
    vrp = Model()
    locs, types = pyvrp_fleet(vrp, sub, data)
    copies = Counter(v for v, _, _ in nodes)
    groups = {v: vrp.add_client_group(required=False) for v, n in copies.items() if n > 1}
    # as in the planner's peer: all routes' arc cost together stay below the smallest prize
    positive = [p for _, p, _ in nodes if p > 0]
    unit = (int(data.cost.max(initial=0)) * (len(used) + problem.q) + 1) / max(min(positive, default=1.0),
                                                                                MIN_PRIZE_BYTES)
    for v, prize, deadline in nodes:
        late = {} if deadline is None else {"tw_late": max(int((deadline - takeoff) * ticks), 0)}
        vrp.add_client(locs[where[v]], service_duration=int(data.service[where[v]]), prize=int(round(prize * unit)),
                       required=False, group=groups.get(v), **late)
    result = vrp.solve(stop=MaxIterations(settings.pyvrp_iterations), seed=inputs.seed, display=False,
                       collect_stats=False)
    return pyvrp_routes(result, types, problem.q, [v for v, _, _ in nodes])
