"""The mission cost ``Q_total`` of eq. 4 with the penalty terms of section 4 (Figs. 8-9, Table 1).

Per UAV ``j`` the operation cost ``Q(U_j)`` is its travel time (the base cost of eq. 4), plus
``VIOLATION_WEIGHT * prize_weight`` per second over budget (the time violation of Fig. 8c) and,
in collaborative mode, ``DIFF_WEIGHT`` per second of unused time ``T_diff > 0`` (eq. 13): the
paper's collaborative planner drives ``T_diff`` to zero, the non-collaborative one ignores it.
``Q_total`` adds ``prize_weight`` per unit of uncollected priority.

Paper ambiguity: the weights are not given. ``prize_weight`` is chosen so that one node of the
smallest positive prize outweighs the whole fleet's time budget, so for feasible plans the cost
orders them by collected priority first and by travel time second (the mission objective of
section 2: maximise met sensors, then minimise route length). ``DIFF_WEIGHT < 1`` so that the
``T_diff`` term never rewards flying a longer path for the same nodes.
"""

from __future__ import annotations

import numpy as np

from ..problem import Problem, Routes
from .settings import Mode

#: Cost per second of unused time (``T_diff > 0``) in collaborative mode.
DIFF_WEIGHT = 0.5
#: Cost per second of budget violation, in units of :func:`prize_weight`.
VIOLATION_WEIGHT = 10.0


def prize_weight(problem: Problem) -> float:
    """Cost of one unit of uncollected priority: the fleet's total budget over the smallest prize."""
    return budget_over_prize(problem.budget, problem.prize)


def budget_over_prize(budgets: np.ndarray, prizes: np.ndarray) -> float:
    """:func:`prize_weight` of a fleet with routing ``budgets`` (s) over nodes of ``prizes``."""
    prizes = np.asarray(prizes, dtype=float)
    positive = prizes[prizes > 0]
    smallest = float(positive.min()) if positive.size else 1.0
    return (float(np.sum(np.maximum(np.asarray(budgets, dtype=float), 0.0))) + 1.0) / smallest


def durations(problem: Problem, routes: Routes) -> np.ndarray:
    """(q,) operation duration ``T_U_j`` of every route."""
    return np.array([problem.route_duration(k, r) for k, r in enumerate(routes)])


def time_difference(problem: Problem, routes: Routes) -> np.ndarray:
    """(q,) ``T_diff = T_max - T_U_j`` of eq. 13 (negative when a UAV is over budget)."""
    return problem.budget - durations(problem, routes)


def vehicle_costs(problem: Problem, routes: Routes, mode: str) -> np.ndarray:
    """(q,) operation cost ``Q(U_j)`` of every UAV (Table 1, row 1)."""
    travel = np.array([problem.route_distance(k, r) for k, r in enumerate(routes)]) / problem.speed
    return operation_costs(travel, time_difference(problem, routes), mode, prize_weight(problem))


def operation_costs(travel_s: np.ndarray, t_diff: np.ndarray, mode: str, weight: float) -> np.ndarray:
    """``Q(U_j)`` from each UAV's travel time and ``T_diff`` (s), ``weight`` = :func:`prize_weight`:
    the planned routes' (:func:`vehicle_costs`) and the flown tracks' (``flight_log``) alike."""
    travel_s, t_diff = np.asarray(travel_s, dtype=float), np.asarray(t_diff, dtype=float)
    cost = travel_s + VIOLATION_WEIGHT * weight * np.maximum(-t_diff, 0.0)
    if Mode(mode) is Mode.COLLABORATIVE:
        cost = cost + DIFF_WEIGHT * np.maximum(t_diff, 0.0)
    return cost


def total_cost(problem: Problem, routes: Routes, mode: str) -> float:
    """``Q_total`` of eq. 4: the UAVs' costs plus the penalty for uncollected priority."""
    uncollected = float(problem.prize.sum()) - problem.total_prize(routes)
    return float(vehicle_costs(problem, routes, mode).sum()) + prize_weight(problem) * uncollected
