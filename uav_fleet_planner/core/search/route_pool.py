"""Route pool and set-packing recombination (the SP step of ILS-SP, Subramanian, Uchoa & Ochi
2013): the search keeps the routes of the plans it meets, and now and then a MILP picks the set
of them that collects the most priority with every node visited at most once and every UAV
flying at most one route. It recombines routes that never met in one plan, which neither DE
nor ILS does: two good routes of different plans that share no node.

UAVs with the same start, end, speed, budget, fixed time and allowed nodes form a *class*; a
route of one serves any UAV of its class (Chao's TOP instances have one class of m vehicles).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import csc_array

from .evaluate import IMPROVEMENT_EPS, state_from_routes

#: Visits (route nodes) the pool holds, the size of its set-packing MILP; past it the routes
#: seen longest ago leave.
POOL_VISITS = 20000
#: Branch-and-bound nodes per MILP, so a run ended by generations stays deterministic.
NODE_LIMIT = 2000


def vehicle_classes(inst: tuple) -> np.ndarray:
    """(q,) class of each UAV: equal start and end distances, speed, budget, fixed time, mask."""
    D, speed, budget, fixed, allowed = inst[0], inst[3], inst[4], inst[5], inst[6]
    q, n = allowed.shape
    seen: dict[bytes, int] = {}
    cls = np.empty(q, dtype=np.int64)
    for k in range(q):
        key = b"".join(np.ascontiguousarray(a).tobytes() for a in (
            D[n + k, :n], D[n + q + k, :n], D[n + k, n + q + k], speed[k], budget[k], fixed[k], allowed[k]))
        cls[k] = seen.setdefault(key, len(seen))
    return cls


class RoutePool:
    """Distinct routes (by class and node set, the shortest order kept) of the plans added."""

    def __init__(self, inst: tuple):
        self.inst = inst
        self.cls = vehicle_classes(inst)
        self.routes: dict[tuple, tuple[float, np.ndarray]] = {}  # (class, nodes) -> (time, order)
        self.new = 0  # routes added since the last :meth:`recombine`
        self.visits = 0  # nodes of all routes held

    def add(self, state: tuple) -> None:
        """Add every non-empty route of ``state``."""
        rt, rl, dur = state[0], state[1], state[2]
        for k in np.flatnonzero(rl > 0):
            order = rt[k, 1 : rl[k] + 1]
            key = (int(self.cls[k]), tuple(sorted(order.tolist())))
            old = self.routes.get(key)
            if old is None:
                self.new += 1
            elif old[0] <= dur[k]:
                self.routes[key] = self.routes.pop(key)  # seen again: most recent
                continue
            else:
                del self.routes[key]
                self.visits -= len(key[1])
            self.routes[key] = (float(dur[k]), order.copy())
            self.visits += len(key[1])
            while self.visits > POOL_VISITS:
                oldest = next(iter(self.routes))
                del self.routes[oldest]
                self.visits -= len(oldest[1])

    def recombine(self, incumbent: float, time_limit: float | None = None) -> tuple | None:
        """The best plan made of pool routes (a state) when it beats ``incumbent`` collected
        priority, else ``None``. ``time_limit``: seconds for the LP and for the MILP (``None``:
        the MILP ends on :data:`NODE_LIMIT` only, which is deterministic).

        The LP relaxation comes first: a route whose reduced cost exceeds the LP bound minus
        ``incumbent`` is in no plan better than the incumbent, so it leaves the MILP (reduced-cost
        fixing), and when the bound itself is no better, the MILP is not run."""
        self.new = 0
        if not self.routes or (time_limit is not None and time_limit <= 0):
            return None
        started = time.perf_counter()
        limit = {} if time_limit is None else {"time_limit": time_limit}
        prize = self.inst[1]
        n, q = len(prize), len(self.cls)
        keys = list(self.routes)
        gain = np.array([prize[list(nodes)].sum() for _, nodes in keys])
        classes = np.array([c for c, _ in keys])
        rows = np.concatenate([np.array(nodes, dtype=np.int64) for _, nodes in keys] + [n + classes])
        cols = np.concatenate([np.repeat(np.arange(len(keys)), [len(nodes) for _, nodes in keys]),
                               np.arange(len(keys))])
        uavs = np.bincount(self.cls)  # per class
        A = csc_array((np.ones(len(rows)), (rows, cols)), shape=(n + len(uavs), len(keys)))
        upper = np.concatenate([np.ones(n), uavs])
        lp = linprog(-gain, A_ub=A, b_ub=upper, bounds=(0, 1), method="highs", options=limit)
        if lp.status != 0 or -lp.fun <= incumbent + IMPROVEMENT_EPS:
            return None
        keep = np.flatnonzero(lp.lower.marginals <= -lp.fun - incumbent + IMPROVEMENT_EPS)
        if time_limit is not None:
            limit["time_limit"] = time_limit - (time.perf_counter() - started)
            if limit["time_limit"] <= 0:
                return None
        res = milp(-gain[keep], integrality=np.ones(len(keep)), bounds=Bounds(0, 1),
                   constraints=LinearConstraint(A[:, keep], -np.inf, upper),
                   options={**limit, "node_limit": NODE_LIMIT, "mip_rel_gap": 0.0})
        if res.x is None or -res.fun <= incumbent + IMPROVEMENT_EPS:
            return None
        routes: list[list[int]] = [[] for _ in range(q)]
        free = [list(np.flatnonzero(self.cls == c)) for c in range(len(uavs))]
        for j in keep[res.x > 0.5]:
            routes[free[classes[j]].pop(0)] = self.routes[keys[j]][1].tolist()
        return state_from_routes(self.inst, routes)
