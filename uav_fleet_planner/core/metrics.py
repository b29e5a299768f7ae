"""The performance indices of Table 1, per UAV and in total, and their text/CSV/Markdown tables.

Per UAV ``j``: operation cost ``Q(U_j)`` (:func:`.cost.vehicle_costs`), operation duration
``T_U`` (take-off to landing), time difference ``T_diff = T_max - T_U`` (eq. 13) with ``T_max``
the routing budget, i.e. the battery the UAV starts the plan with less its reserve
(``endurance - reserve - duration`` for a first plan: the slack the search sees), visited
sensors, travelled distance, time violation ``max(0, -T_diff)`` and the priority it collects.
For the fleet: the sums, plus the collected priority and its share of the priority still to
collect. :data:`PAPER_TABLE1` holds the paper's figures.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence, Union

from . import table
from .checks import check_integer, check_items, check_number, check_unique
from .search.cost import vehicle_costs
from .plan import Plan, UavPlan
from .problem import Problem, Routes
from .scenario import Scenario


@dataclass
class UavMetrics:
    """Table 1's indices for one UAV."""

    uav_id: str
    operation_cost: float
    operation_duration_s: float
    time_difference_s: float
    visited_sensors: int
    travelled_distance_m: float
    time_violation_s: float
    collected_priority: float = 0.0  # summed rho of the sensors this UAV reads


@dataclass(frozen=True)
class Metrics:
    """Table 1 for a fleet, plus the collected priority (NaN: not known, as in the paper's table).

    Raises ValueError (``"field: why"``) when a field is of the wrong type or out of its range."""

    uavs: list[UavMetrics]
    n_sensors: int  # alive sensors still to collect when the plan starts
    collected_priority: float
    total_priority: float

    def __post_init__(self) -> None:
        check_items("uavs", self.uavs, UavMetrics)
        check_unique("uavs", [u.uav_id for u in self.uavs])
        check_integer("n_sensors", self.n_sensors)
        check_number("collected_priority", self.collected_priority, 0.0, finite=False)
        check_number("total_priority", self.total_priority, 0.0, finite=False)

    def total(self, name: str) -> float:
        """Sum of index ``name`` (a :class:`UavMetrics` field) over the UAVs."""
        return float(sum(getattr(u, name) for u in self.uavs))

    @property
    def visited_sensors(self) -> int:
        """Sensors the fleet reads."""
        return int(self.total("visited_sensors"))

    @property
    def collected_priority_share(self) -> float:
        """Collected priority over the priority of all sensors still to collect (0..1)."""
        return self.collected_priority / self.total_priority if self.total_priority > 0 else float("nan")

    def to_dict(self) -> dict:
        """A JSON-ready mapping; :meth:`from_dict` reads it back."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Metrics":
        """The metrics written by :meth:`to_dict`."""
        return cls(**{**d, "uavs": [UavMetrics(**u) for u in d["uavs"]]})


def compute_metrics(scenario: Scenario, plan: Plan, problem: Problem, routes: Routes) -> Metrics:
    """Table 1 of ``plan``; ``problem``/``routes`` are the search's, one vehicle per alive UAV in order."""
    return route_metrics(scenario, plan.uavs, plan.mode, plan.collected, problem, routes)


def route_metrics(scenario: Scenario, uavs: Sequence[UavPlan], mode: str, collected: Sequence[int],
                  problem: Problem, routes: Routes) -> Metrics:
    """Table 1 of the routes ``uavs`` flown in ``mode`` after ``collected`` were read (the parts of a
    plan, before it is built); ``problem``/``routes`` as for :func:`compute_metrics`."""
    alive = [u for u in uavs if u.alive]
    if len(alive) != problem.q or len(routes) != problem.q:
        raise ValueError(f"{len(alive)} alive UAVs, {problem.q} vehicles and {len(routes)} routes differ")
    costs = iter(vehicle_costs(problem, routes, mode)) if routes else iter(())
    done = set(collected)
    todo = [s for s in scenario.sensors if s.alive and s.id not in done]
    rho = {s.id: s.rho for s in todo}
    rows = []
    for u in uavs:
        duration = u.duration_s
        rows.append(UavMetrics(
            uav_id=u.uav_id,
            operation_cost=float(next(costs)) if u.alive else 0.0,
            operation_duration_s=duration,
            time_difference_s=u.budget_s - duration if u.alive else 0.0,
            visited_sensors=len(u.sensor_ids),
            travelled_distance_m=u.distance_m,
            time_violation_s=max(0.0, duration - u.budget_s) if u.alive else 0.0,
            collected_priority=float(sum(rho.get(i, 0.0) for i in u.sensor_ids)),
        ))
    visited = {i for u in uavs for i in u.sensor_ids}
    return Metrics(rows, len(todo), float(sum(s.rho for s in todo if s.id in visited)),
                   float(sum(s.rho for s in todo)))


def _paper(cost, duration, diff, visited, distance) -> Metrics:
    uavs = [UavMetrics(f"uav_{j + 1}", c * 1e3, t, d, v, m, 0.0)
            for j, (c, t, d, v, m) in enumerate(zip(cost, duration, diff, visited, distance))]
    return Metrics(uavs, 128, float("nan"), float("nan"))


#: Table 1 of the paper (non-collaborative and collaborative DE planner, 128 sensors, 4 UAVs).
PAPER_TABLE1 = {
    "non_collaborative": _paper((0.698, 0.452, 0.583, 0.413), (1665, 3538, 1945, 3577),
                                (1935, 62, 1655, 23), (12, 32, 18, 37), (825, 1498, 745, 1237)),
    "collaborative": _paper((0.419, 0.311, 0.387, 0.298), (3581, 3568, 3504, 3537),
                            (19, 32, 96, 63), (26, 35, 28, 37), (1901, 1348, 1704, 1197)),
}

#: Table 1's rows: (label, UavMetrics field, number format).
ROWS = (
    ("Operation cost Q(U_j)", "operation_cost", "{:.1f}"),
    ("Operation duration T_U (s)", "operation_duration_s", "{:.1f}"),
    ("Time difference T_diff (s)", "time_difference_s", "{:+.1f}"),
    ("Visited sensors", "visited_sensors", "{:d}"),
    ("Travelled distance (m)", "travelled_distance_m", "{:.1f}"),
    ("Time violation (s)", "time_violation_s", "{:.1f}"),
)


def _as_metrics(item: Union[Plan, Metrics]) -> Metrics:
    return item if isinstance(item, Metrics) else Metrics.from_dict(item.metrics)


def table_rows(items: Sequence[Union[Plan, Metrics]]) -> list[list[str]]:
    """Table 1 as rows ``[index, uav, value per item...]``; per-UAV rows, then a ``sum`` row."""
    ms = [_as_metrics(m) for m in items]
    n_uav = max(len(m.uavs) for m in ms)
    rows: list[list[str]] = []
    for label, name, fmt in ROWS:
        for j in range(n_uav):
            cells = [fmt.format(getattr(m.uavs[j], name)) if j < len(m.uavs) else "" for m in ms]
            rows.append([label, f"U_{j + 1}", *cells])
        total = [fmt.format(int(m.total(name)) if fmt == "{:d}" else m.total(name)) for m in ms]
        if name == "visited_sensors":
            total = [f"{t}/{m.n_sensors}" for t, m in zip(total, ms)]
        rows.append([label, "sum", *total])
    rows.append(["Collected priority", "sum", *[_share(m) for m in ms]])
    return rows


def _share(m: Metrics) -> str:
    if math.isnan(m.collected_priority):
        return "-"
    return f"{m.collected_priority:.0f}/{m.total_priority:.0f} ({100 * m.collected_priority_share:.1f}%)"


def table1(*items: Union[Plan, Metrics], labels: Sequence[str] | None = None) -> str:
    """Table 1 as aligned text, one column per plan (or metrics), side by side."""
    rows, previous = [], None
    for r in table_rows(items):
        rows.append([r[0] if r[0] != previous else "", *r[1:]])
        previous = r[0]
    return table.text(["Index", "UAV", *_labels(items, labels)], rows, align="<<>", rule=True)


def _labels(items: Sequence[Union[Plan, Metrics]], labels: Sequence[str] | None) -> list[str]:
    if labels is not None:
        return list(labels)
    return [item.mode if isinstance(item, Plan) else f"plan {i + 1}" for i, item in enumerate(items)]


def table1_csv(*items: Union[Plan, Metrics], labels: Sequence[str] | None = None) -> str:
    """Table 1 as CSV text with columns ``index,uav,<label>...``."""
    return table.csv_text(["index", "uav", *_labels(items, labels)], table_rows(items))


def table1_markdown(*items: Union[Plan, Metrics], labels: Sequence[str] | None = None) -> str:
    """Table 1 as a Markdown table."""
    return table.markdown(["Index", "UAV", *_labels(items, labels)], table_rows(items), align="<<>") + "\n"
