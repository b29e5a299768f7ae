"""Table 1 as flown: status samples of each UAV, accumulated during a mission, turned into metrics.

:class:`FlightLog` keeps the samples (time, state, position, battery, sensors collected) the
proxies report; :func:`flown_metrics` computes, per UAV of the scenario, the indices of Table 1
from them and returns the :class:`~..metrics.Metrics` of :mod:`..metrics`, so the text, CSV and
Markdown tables (:func:`~..metrics.table1` and friends) print plans and flights side by side::

    table1(plan, flown_metrics(log, scenario), labels=["planned", "flown"])

As flown, per UAV:

* operation duration ``T_U``: from the first sample out of IDLE (take-off) to the first sample in
  a terminal state (LANDED, FAILED or LOST) after it; the last sample when there is none yet;
* time difference ``T_max - T_U`` with ``T_max`` the routing budget ``endurance_s - reserve_s``
  (:mod:`..metrics`'s definition);
* visited sensors: the sensors the UAV reports collected;
* travelled distance: the sum of the horizontal sample-to-sample distances;
* time violation ``max(0, -T_diff)``;
* collected priority: the summed priority of the alive sensors the UAV reports collected;
* operation cost ``Q(U_j)``: the planner's cost function (:func:`..search.cost.operation_costs`)
  on the flown track: travelled distance over the UAV's speed, plus the same penalties on
  ``T_diff`` in the plan's ``mode``; the violation weight is :func:`..search.cost.prize_weight`
  of the scenario's budgets over its sensors' priorities.

A UAV that never took off gets zeros. The precision is that of the sampling (the proxies publish
at ``status_rate_hz``). Samples are sorted by time per UAV, so arrival order does not matter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable

from ..vehicle import TERMINAL_STATES, VehicleState, VehicleStatus
from ..metrics import Metrics, UavMetrics, table1
from ..scenario import Scenario
from ..search.cost import budget_over_prize, operation_costs
from ..search.settings import Mode


@dataclass(frozen=True)
class Sample:
    """One status sample of one UAV."""

    t: float  # s (the mission clock)
    state: VehicleState
    x: float  # local ENU (m)
    y: float
    battery_s: float  # endurance left (s)
    collected: tuple[int, ...]  # sensor ids collected so far (cumulative)


@dataclass
class FlightLog:
    """Status samples per UAV id."""

    samples: dict[str, list[Sample]] = field(default_factory=dict)

    def record(self, uav_id: str, t: float, state: int, x: float, y: float, battery_s: float,
               collected: Iterable[int] = ()) -> None:
        """Add a sample; ``state`` is a :class:`VehicleState` or its integer (UavStatus.state)."""
        values = (t, x, y, battery_s)
        if not all(math.isfinite(float(v)) for v in values):
            raise ValueError(f"sample of {uav_id} at t={t}: non-finite time, position or battery")
        self.samples.setdefault(uav_id, []).append(
            Sample(float(t), VehicleState(int(state)), float(x), float(y), float(battery_s),
                   tuple(int(i) for i in collected)))

    def record_status(self, t: float, status: VehicleStatus) -> None:
        """Add a backend status as a sample at time ``t``."""
        self.record(status.uav_id, t, status.state, status.x, status.y, status.battery_s, status.collected)

    def track(self, uav_id: str) -> list[Sample]:
        """The samples of ``uav_id`` in time order (empty if none)."""
        return sorted(self.samples.get(uav_id, []), key=lambda s: s.t)


def flight_window(samples: list[Sample]) -> tuple[float, float] | None:
    """(take-off, landing) times of time-ordered ``samples``, or None when the UAV never left IDLE."""
    start = next((i for i, s in enumerate(samples) if s.state is not VehicleState.IDLE), None)
    if start is None:
        return None
    end = next((s for s in samples[start:] if s.state in TERMINAL_STATES), samples[-1])
    return samples[start].t, end.t


def travelled_distance(samples: list[Sample]) -> float:
    """Sum of the horizontal distances between consecutive samples (m)."""
    return float(sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(samples, samples[1:])))


def flown_metrics(log: FlightLog, scenario: Scenario, mode: str = Mode.COLLABORATIVE) -> Metrics:
    """Table 1 of the flight in ``log``, one row per UAV of ``scenario`` in its order; ``mode`` is
    the plan's (the operation cost's penalty on unused time is collaborative only).

    Raises ValueError when the log holds a UAV the scenario does not know.
    """
    known = [u.id for u in scenario.uavs]
    unknown = sorted(set(log.samples) - set(known))
    if unknown:
        raise ValueError(f"flight log has UAVs not in scenario {scenario.name!r}: {', '.join(unknown)} "
                         f"(known: {', '.join(known)})")
    alive = scenario.alive_sensors
    rho = {s.id: s.rho for s in alive}
    weight = budget_over_prize([u.budget_s for u in scenario.uavs], list(rho.values()))
    rows, collected = [], set()
    for u in scenario.uavs:
        track = log.track(u.id)
        window = flight_window(track)
        ids = set(track[-1].collected) if track else set()
        collected |= ids
        priority = float(sum(rho.get(i, 0.0) for i in ids))
        if window is None:
            rows.append(UavMetrics(u.id, 0.0, 0.0, 0.0, len(ids), travelled_distance(track), 0.0, priority))
            continue
        duration = window[1] - window[0]
        distance = travelled_distance(track)
        cost = operation_costs([distance / u.speed_mps], [u.budget_s - duration], mode, weight)[0]
        rows.append(UavMetrics(
            uav_id=u.id,
            operation_cost=float(cost),
            operation_duration_s=duration,
            time_difference_s=u.budget_s - duration,
            visited_sensors=len(ids),
            travelled_distance_m=distance,
            time_violation_s=max(0.0, duration - u.budget_s),
            collected_priority=priority,
        ))
    return Metrics(rows, len(alive), float(sum(s.rho for s in alive if s.id in collected)),
                   float(sum(s.rho for s in alive)))


def flown_table1(log: FlightLog, scenario: Scenario, label: str = "flown", mode: str = Mode.COLLABORATIVE) -> str:
    """Table 1 of the flight as aligned text (:func:`..metrics.table1`)."""
    return table1(flown_metrics(log, scenario, mode), labels=[label])
