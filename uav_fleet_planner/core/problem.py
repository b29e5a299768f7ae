"""The routing problem the search works on: a prize-collecting team orienteering instance.

A scenario becomes a :class:`Problem` once its sensors are merged into collection points:
each visit node is a collection point with a prize (the summed priority of its sensors) and
a service time (the hover time needed to upload them). The Chao benchmark maps onto the same
class with unit speed and no service time, so the planner and its peers are compared on one
model and judged by one feasibility check (:func:`check_routes`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Sequence

import numpy as np
from scipy.spatial.distance import cdist

if TYPE_CHECKING:
    from .airspace import Detours

#: Slack allowed on the duration budget when checking a route (seconds / length units).
FEASIBILITY_TOLERANCE = 1e-6

Routes = list[list[int]]


@dataclass(frozen=True, eq=False)
class Problem:
    """Visit nodes ``0..n-1`` and ``q`` vehicles that each start at ``start_xy[k]``,
    end at ``end_xy[k]`` and may spend at most ``budget[k]`` on
    ``fixed_time[k] + travel + sum(service)``; travel time is distance / ``speed[k]``.

    Distances are straight lines, or with ``detours`` (:meth:`.airspace.Airspace.detours` of
    the points ``xy, start_xy, end_xy`` in that order) the shortest paths around no-fly zones.
    """

    xy: np.ndarray  # (n, 2) visit node positions
    prize: np.ndarray  # (n,) value of visiting a node (>= 0)
    service: np.ndarray  # (n,) time spent at a node (hover/upload)
    start_xy: np.ndarray  # (q, 2)
    end_xy: np.ndarray  # (q, 2)
    speed: np.ndarray  # (q,) ground speed
    budget: np.ndarray  # (q,) usable time per vehicle
    fixed_time: np.ndarray = field(default=None)  # (q,) take-off + landing time
    name: str = "problem"
    detours: Detours | None = None  # shortest allowed paths between the n + 2q points

    def __post_init__(self) -> None:
        def arr(v, shape_tail: tuple[int, ...]) -> np.ndarray:
            a = np.asarray(v, dtype=float)
            return a.reshape((-1,) + shape_tail) if a.size else np.zeros((0,) + shape_tail)

        object.__setattr__(self, "xy", arr(self.xy, (2,)))
        object.__setattr__(self, "prize", arr(self.prize, ()))
        object.__setattr__(self, "service", arr(self.service, ()))
        object.__setattr__(self, "start_xy", arr(self.start_xy, (2,)))
        end = np.asarray(self.end_xy, dtype=float)
        if end.shape == (2,):
            end = np.tile(end, (len(self.start_xy), 1))
        object.__setattr__(self, "end_xy", arr(end, (2,)))
        q = len(self.start_xy)
        for name in ("speed", "budget"):
            object.__setattr__(self, name, np.broadcast_to(arr(getattr(self, name), ()), (q,)).copy())
        fixed = np.zeros(q) if self.fixed_time is None else self.fixed_time
        object.__setattr__(self, "fixed_time", np.broadcast_to(arr(fixed, ()), (q,)).copy())
        n = len(self.xy)
        if self.prize.shape != (n,) or self.service.shape != (n,):
            raise ValueError(f"{self.name}: prize and service must have one entry per node ({n})")
        if self.end_xy.shape != (q, 2):
            raise ValueError(f"{self.name}: end_xy must be one point or one per vehicle ({q})")
        for name in ("xy", "prize", "service", "start_xy", "end_xy", "speed", "budget", "fixed_time"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{self.name}: {name} has a non-finite value")
        if np.any(self.speed <= 0):
            raise ValueError(f"{self.name}: speed must be > 0")
        if self.detours is not None and self.detours.matrix.shape != (n + 2 * q,) * 2:
            raise ValueError(f"{self.name}: detours must cover the {n + 2 * q} nodes, starts and ends")

    @property
    def n(self) -> int:
        """Number of visit nodes."""
        return len(self.xy)

    @property
    def q(self) -> int:
        """Number of vehicles."""
        return len(self.start_xy)

    @cached_property
    def extended_dist(self) -> np.ndarray:
        """(n + 2q, n + 2q) distances between the nodes, the starts and the ends, in that order
        (the search's extended node ids)."""
        if self.detours is not None:
            return self.detours.matrix
        return _pairwise(*(np.vstack([self.xy, self.start_xy, self.end_xy]).reshape(-1, 2),) * 2)

    def via(self, a: int, b: int) -> list[tuple[float, float]]:
        """Turn points between extended nodes ``a`` and ``b`` (none for a straight leg)."""
        return [] if self.detours is None else self.detours.via(a, b)

    @cached_property
    def dist(self) -> np.ndarray:
        """(n, n) distances between visit nodes."""
        return _pairwise(self.xy, self.xy) if self.detours is None else self.extended_dist[:self.n, :self.n]

    @cached_property
    def dist_start(self) -> np.ndarray:
        """(q, n) distance from each vehicle's start to each node."""
        if self.detours is None:
            return _pairwise(self.start_xy, self.xy)
        return self.extended_dist[self.n:self.n + self.q, :self.n]

    @cached_property
    def dist_end(self) -> np.ndarray:
        """(q, n) distance from each node to each vehicle's end."""
        if self.detours is None:
            return _pairwise(self.end_xy, self.xy)
        return self.extended_dist[self.n + self.q:, :self.n]

    @cached_property
    def dist_start_end(self) -> np.ndarray:
        """(q,) distance of the direct flight start -> end."""
        if self.detours is None:
            return np.hypot(*(self.end_xy - self.start_xy).T)
        k = np.arange(self.q)
        return self.extended_dist[self.n + k, self.n + self.q + k]

    def route_distance(self, k: int, route: Sequence[int]) -> float:
        """Path length of vehicle ``k`` flying start -> route -> end."""
        if len(route) == 0:
            return float(self.dist_start_end[k])
        r = np.asarray(route, dtype=int)
        if len(r) < 2:
            inner = 0.0
        elif self.detours is None:
            inner = float(np.hypot(*np.diff(self.xy[r], axis=0).T).sum())
        else:
            inner = float(self.dist[r[:-1], r[1:]].sum())
        return float(self.dist_start[k, r[0]]) + inner + float(self.dist_end[k, r[-1]])

    def route_duration(self, k: int, route: Sequence[int]) -> float:
        """Time vehicle ``k`` needs for the route: fixed time, travel and service."""
        r = np.asarray(route, dtype=int)
        service = float(self.service[r].sum()) if len(r) else 0.0
        return float(self.fixed_time[k]) + self.route_distance(k, route) / float(self.speed[k]) + service

    def route_prize(self, route: Sequence[int]) -> float:
        """Prize collected along a route."""
        return float(self.prize[np.asarray(route, dtype=int)].sum()) if len(route) else 0.0

    def total_prize(self, routes: Routes) -> float:
        """Prize collected by all routes (each node counted once)."""
        visited = sorted({i for r in routes for i in r})
        return float(self.prize[visited].sum()) if visited else 0.0


def _pairwise(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    return cdist(a, b)


def check_routes(problem: Problem, routes: Routes, tolerance: float = FEASIBILITY_TOLERANCE) -> list[str]:
    """Every reason ``routes`` is not a feasible solution of ``problem`` (empty when feasible).

    The one feasibility check shared by the planner, the peers in the benchmark and the tests:
    one route per vehicle, node ids in range, no node visited twice, every non-empty route within
    budget. An empty route (the vehicle is not sent) is always feasible, even when its start is
    farther from its end than the budget reaches: the empty plan is the trivially feasible one.
    """
    errors: list[str] = []
    if len(routes) != problem.q:
        errors.append(f"expected {problem.q} routes, got {len(routes)}")
    seen: dict[int, int] = {}
    for k, route in enumerate(routes):
        for i in route:
            if not (0 <= int(i) < problem.n):
                errors.append(f"route {k}: node {i} out of range 0..{problem.n - 1}")
            elif int(i) in seen:
                errors.append(f"route {k}: node {i} already visited by route {seen[int(i)]}")
            else:
                seen[int(i)] = k
        if len(route) and k < problem.q and not any(e.startswith(f"route {k}: node") for e in errors):
            duration = problem.route_duration(k, route)
            if duration > problem.budget[k] + tolerance:
                errors.append(
                    f"route {k}: duration {duration:.6f} exceeds budget {problem.budget[k]:.6f}"
                )
    return errors
