"""OR-Tools and PyVRP as peers of the planner, on the same :class:`Problem`.

Both peers need integer data. :class:`IntegerData` scales every duration to ticks and rounds it
*up* (so a solution that fits the integer budget also fits the float one), rounds the usable
budget ``budget - fixed_time`` *down*, and scales the prizes by one common factor. The arc
cost both peers minimise next to the dropped prizes is the travel time (fine for OR-Tools,
coarse for PyVRP); the prize factor makes the summed arc cost of all routes smaller than the
smallest prize, so the cost only breaks ties in favour of shorter routes.

Each adapter is ``solve_x(problem, time_limit, seed) -> routes``; model building counts
against ``time_limit``. The returned routes are judged by :func:`check_routes` by the caller.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core.problem import Problem, Routes

#: Duration ticks per unit of the largest budget (rounding error <= 1e-6 budget per arc).
TIME_TICKS = 10**6
#: Arc-cost units per unit of the largest budget for PyVRP: coarse, so that the scaled prizes
#: stay small next to the penalties of its penalty manager (at most 1e5 per tick of excess).
PYVRP_COST_TICKS = 10**3
#: Shortest time given to a peer's search even when model building used up the budget.
MIN_SEARCH_TIME = 0.1


class PeerUnavailable(ImportError):
    """A peer's package is not installed."""


@dataclass(frozen=True)
class IntegerData:
    """A :class:`Problem` in integers over locations ``0..n-1`` (visit nodes) then depots."""

    start: list[int]  # (q,) location of each vehicle's start
    end: list[int]  # (q,) location of each vehicle's end
    locations: np.ndarray  # (L, 2) visit nodes, then the distinct start/end points
    travel: np.ndarray  # (q, L, L) travel ticks, rounded up
    cost: np.ndarray  # (q, L, L) tie-break arc cost
    service: np.ndarray  # (n,) service ticks, rounded up
    capacity: np.ndarray  # (q,) usable ticks, rounded down (negative: vehicle cannot fly)
    prize: np.ndarray  # (n,) scaled prizes

    @classmethod
    def from_problem(cls, problem: Problem, cost_ticks: int = TIME_TICKS) -> IntegerData:
        """Scale ``problem`` with ``cost_ticks`` arc-cost units per unit of the largest budget."""
        n, q = problem.n, problem.q
        depots: list[tuple[float, float]] = []
        for p in [*map(tuple, problem.start_xy), *map(tuple, problem.end_xy)]:
            if p not in depots:
                depots.append(p)
        start = [n + depots.index(tuple(p)) for p in problem.start_xy]
        end = [n + depots.index(tuple(p)) for p in problem.end_xy]
        locations = np.vstack([problem.xy, np.array(depots).reshape(-1, 2)])
        if problem.detours is None:
            diff = locations[:, None, :] - locations[None, :, :]
            dist = np.sqrt((diff * diff).sum(axis=-1))
        else:  # the shortest allowed paths around no-fly zones, as the planner sees them
            points = [*map(tuple, problem.start_xy), *map(tuple, problem.end_xy)]
            ext = np.array([*range(n), *(n + points.index(d) for d in depots)])
            dist = problem.extended_dist[np.ix_(ext, ext)]
        horizon = max(float(problem.budget.max()), 1e-9)
        time_scale, cost_scale = TIME_TICKS / horizon, cost_ticks / horizon
        seconds = dist[None, :, :] / problem.speed[:, None, None]
        travel = np.ceil(seconds * time_scale).astype(np.int64)
        cost = np.rint(seconds * cost_scale).astype(np.int64)
        service = np.ceil(problem.service * time_scale).astype(np.int64)
        capacity = np.floor((problem.budget - problem.fixed_time) * time_scale).astype(np.int64)
        # The summed arc cost of all routes stays below one unit of the smallest prize.
        max_cost = int(cost.max(initial=0)) * (n + q) if n else 0
        # At least 100 units for the smallest prize keeps the prizes' ratios within 0.5 %.
        positive = problem.prize[problem.prize > 0]
        unit = max(max_cost + 1, 100) / positive.min() if len(positive) else 0.0
        prize = np.rint(problem.prize * unit).astype(np.int64)
        return cls(start, end, locations, travel, cost, service, capacity, prize)


def solve_ortools(problem: Problem, time_limit: float, seed: int = 0) -> Routes:
    """Prize-collecting routing with OR-Tools (tabu search, one thread).

    One disjunction per node with the scaled prize as drop penalty, per-vehicle start and
    end, and a time dimension whose transit is travel plus the service of the arc's tail,
    capped at each vehicle's usable budget; the arc cost is the fine travel time. OR-Tools
    routing takes no seed, so ``seed`` is unused and runs differ only through timing.
    """
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError as e:
        raise PeerUnavailable("ortools is not installed: pip install .[bench]") from e
    deadline = time.perf_counter() + time_limit  # the budget starts once the solver is loaded
    data = IntegerData.from_problem(problem)
    n, q = problem.n, problem.q
    manager = pywrapcp.RoutingIndexManager(len(data.locations), q, data.start, data.end)
    routing = pywrapcp.RoutingModel(manager)
    transits = []
    for k in range(q):
        transit = data.travel[k].copy()
        transit[:n] += data.service[:, None]
        transits.append(routing.RegisterTransitMatrix(transit.tolist()))
        routing.SetArcCostEvaluatorOfVehicle(routing.RegisterTransitMatrix(data.cost[k].tolist()), k)
    routing.AddDimensionWithVehicleTransitAndCapacity(
        transits, 0, data.capacity.tolist(), True, "time"
    )
    for i in range(n):
        routing.AddDisjunction([manager.NodeToIndex(i)], int(data.prize[i]))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    # Tabu search: on these prize-collecting models it matched or beat guided local search on
    # every TOP instance tried and reached the optimum of tiny ones where GLS stalled.
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.TABU_SEARCH
    params.time_limit.FromMilliseconds(
        int(1000 * max(MIN_SEARCH_TIME, deadline - time.perf_counter()))
    )
    solution = routing.SolveWithParameters(params)
    if solution is None:
        raise RuntimeError(f"OR-Tools found no solution (status {routing.status()})")
    routes: Routes = []
    for k in range(q):
        route, index = [], solution.Value(routing.NextVar(routing.Start(k)))
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index))
            index = solution.Value(routing.NextVar(index))
        routes.append(route)
    return routes


def solve_pyvrp(problem: Problem, time_limit: float, seed: int = 0) -> Routes:
    """Prize-collecting routing with PyVRP (iterated local search, one thread).

    Optional clients with the scaled prizes and their service durations; one vehicle type per
    distinct (start depot, end depot, shift duration = usable budget, speed) and one routing
    profile per distinct speed. PyVRP's best solution is returned even when it is infeasible, for
    :func:`check_routes` to reject.
    """
    Model, MaxRuntime = pyvrp_api("MaxRuntime")
    deadline = time.perf_counter() + time_limit  # the budget starts once the solver is loaded
    data = IntegerData.from_problem(problem, PYVRP_COST_TICKS)
    model = Model()
    locs, types = pyvrp_fleet(model, problem, data)
    for i in range(problem.n):
        model.add_client(locs[i], service_duration=int(data.service[i]), prize=int(data.prize[i]), required=False)
    stop = MaxRuntime(max(MIN_SEARCH_TIME, deadline - time.perf_counter()))
    result = model.solve(stop=stop, seed=seed, display=False, collect_stats=False)
    return pyvrp_routes(result, types, problem.q, list(range(problem.n)))


def pyvrp_api(stop: str):
    """PyVRP's ``Model`` and the stopping criterion ``stop``; :class:`PeerUnavailable` without it."""
    try:
        import pyvrp
        import pyvrp.stop
    except ImportError as e:
        raise PeerUnavailable("pyvrp is not installed: pip install .[bench]") from e
    return pyvrp.Model, getattr(pyvrp.stop, stop)


def pyvrp_fleet(model, problem: Problem, data: IntegerData) -> tuple[list, list[list[int]]]:
    """Add ``data``'s locations, depots, vehicles and edges to a PyVRP ``model`` (clients are the
    caller's): one vehicle type per distinct (start depot, end depot, shift duration = usable
    budget, speed), one routing profile per distinct speed. Returns the locations and, per
    vehicle type, the vehicles of ``problem`` it stands for."""
    q = problem.q
    locs = [model.add_location(x=float(x), y=float(y)) for x, y in data.locations]
    depot_ids = sorted(set(data.start) | set(data.end))
    depots = {i: model.add_depot(locs[i]) for i in depot_ids}
    speeds = sorted(set(problem.speed.tolist()))
    profiles = {s: model.add_profile() for s in speeds} if len(speeds) > 1 else {}
    types: dict[tuple, list[int]] = {}  # identical vehicles share a type
    for k in range(q):
        key = (data.start[k], data.end[k], int(data.capacity[k]), float(problem.speed[k]))
        types.setdefault(key, []).append(k)
    for (start, end, capacity, speed), members in types.items():
        model.add_vehicle_type(
            num_available=len(members),
            start_depot=depots[start],
            end_depot=depots[end],
            shift_duration=capacity,
            profile=profiles.get(speed),
        )
    first = {float(problem.speed[k]): k for k in range(q)}  # a representative per speed
    for s, k in first.items():
        for i in range(len(locs)):
            for j in range(len(locs)):
                if i != j:
                    model.add_edge(
                        locs[i],
                        locs[j],
                        distance=int(data.cost[k, i, j]),
                        duration=int(data.travel[k, i, j]),
                        profile=profiles.get(s),
                    )
    return locs, list(types.values())


def pyvrp_routes(result, types: list[list[int]], q: int, node_of: list[int]) -> Routes:
    """The routes of PyVRP's best solution (infeasible or not, for :func:`check_routes` to
    judge); client ``c`` (in the order added) is node ``node_of[c]``."""
    routes: Routes = [[] for _ in range(q)]
    free = [list(members) for members in types]
    for route in result.best.routes():
        routes[free[route.vehicle_type()].pop(0)] = [node_of[act.idx] for act in route if act.is_client()]
    return routes
