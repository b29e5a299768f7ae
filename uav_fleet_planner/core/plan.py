"""A mission plan: per UAV the ordered stops (collection points) with planned times.

Times are mission seconds (0 = mission start, or the time of the fleet state for a re-plan).
A UAV spends ``takeoff_s`` before leaving its start, flies at ``speed_mps``, hovers
``departure_s - arrival_s`` at each stop, and after the last stop flies to the dock and lands
in ``landing_s``; its ``duration_s`` (take-off to landing) must fit in ``budget_s``.

JSON (:func:`plan_to_json` / :func:`plan_from_json`), one object::

    {"plan_id": 0, "scenario_name": "...", "mode": "collaborative", "algorithm": "memetic",
     "seed": 0, "settings": {...},               # the PlannerSettings used, as a mapping
     "start_time_s": 0.0,                          # mission time the plan starts at
     "uavs": [{"uav_id": "uav_1", "alive": true, "start_x": .., "start_y": .., "dock_x": ..,
               "dock_y": .., "speed_mps": .., "takeoff_s": .., "landing_s": .., "budget_s": ..,
               "stops": [{"cp_id": 3, "sensor_ids": [4, 9], "x": .., "y": .., "lat": .., "lon": ..,
                          "arrival_s": .., "departure_s": ..}, ...]}, ...],
     "abandoned": {"17": "not enough battery in the fleet", ...},   # sensor id -> reason
     "collected": [5, 6],                          # sensors already read before this plan
     "groups": {"uav_1": [1, 2, 5], ...},          # SN-group (precedence-based k-means) per UAV
     "unvisited": [{"x": .., "y": .., "sensor_ids": [17, 21]}, ...],  # collection points on no route
     "note": "",                                   # e.g. why the routes are empty (time limit)
     "metrics": {...},                             # metrics.Metrics as a mapping
     "history": [{"generation": 0, "total_cost": .., "vehicle_cost": [..], "violation": [..],
                  "time_difference": [..]}, ...]}

Positions are local ENU metres, lat/lon degrees, times seconds.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, is_dataclass

import numpy as np
import shapely

from .checks import check_ids, check_integer, check_items, check_number, check_type, check_unique
from .scenario import UINT32_MAX, Scenario, Uav

#: Slack (s, m) allowed when checking a plan's timing.
TIME_TOLERANCE = 1e-6

#: ``cp_id`` of a turn point: a stop a route passes through around a no-fly zone, with no
#: sensors and no hover (the largest uint32, the message field's type).
TURN_POINT_CP_ID = 2**32 - 1

#: Reason recorded for a sensor whose battery died.
SENSOR_DEAD = "sensor dead"


@dataclass(frozen=True)
class Stop:
    """Hover at ``(x, y)`` from ``arrival_s`` to ``departure_s`` and read ``sensor_ids``.

    Raises ValueError (``"field: why"``) when a field is out of its range."""

    cp_id: int
    sensor_ids: list[int]
    x: float
    y: float
    lat: float
    lon: float
    arrival_s: float
    departure_s: float

    def __post_init__(self) -> None:
        check_integer("cp_id", self.cp_id, 0, UINT32_MAX)
        check_ids("sensor_ids", self.sensor_ids, UINT32_MAX)
        if self.turn_point and self.sensor_ids:
            raise ValueError("sensor_ids: a turn point reads no sensors")
        check_number("x", self.x)
        check_number("y", self.y)
        check_number("lat", self.lat, -90.0, 90.0)
        check_number("lon", self.lon, -180.0, 180.0)
        check_number("arrival_s", self.arrival_s)
        check_number("departure_s", self.departure_s)
        if self.departure_s < self.arrival_s:
            raise ValueError(f"departure_s: must be >= arrival_s ({self.arrival_s:g}), got {self.departure_s:g}")

    @property
    def turn_point(self) -> bool:
        """A pass-through point of a detour (no sensors, no hover), not a collection point."""
        return self.cp_id == TURN_POINT_CP_ID


@dataclass(frozen=True)
class UavPlan:
    """The route of one UAV; a UAV with ``alive=False`` has no stops (:func:`check_plan` says
    when it has).

    Raises ValueError (``"field: why"``) when a field is out of its range."""

    uav_id: str
    stops: list[Stop]
    start_x: float
    start_y: float
    dock_x: float
    dock_y: float
    speed_mps: float
    takeoff_s: float
    landing_s: float
    budget_s: float
    alive: bool = True

    def __post_init__(self) -> None:
        check_type("uav_id", self.uav_id, str)
        check_items("stops", self.stops, Stop)
        for key in ("start_x", "start_y", "dock_x", "dock_y"):
            check_number(key, getattr(self, key))
        check_number("speed_mps", self.speed_mps, 0.0, strict_low=True)
        for key in ("takeoff_s", "landing_s", "budget_s"):
            check_number(key, getattr(self, key), 0.0)
        check_type("alive", self.alive, bool)

    @property
    def distance_m(self) -> float:
        """Path length start -> stops -> dock."""
        pts = [(self.start_x, self.start_y)] + [(s.x, s.y) for s in self.stops] + [(self.dock_x, self.dock_y)]
        return float(sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))) if self.alive else 0.0

    @property
    def duration_s(self) -> float:
        """Take-off, flight, hover and landing time (``T_U``)."""
        if not self.alive:
            return 0.0
        hover = sum(s.departure_s - s.arrival_s for s in self.stops)
        return self.takeoff_s + self.distance_m / self.speed_mps + hover + self.landing_s

    @property
    def sensor_ids(self) -> list[int]:
        """Sensors read along the route, in visit order."""
        return [i for s in self.stops for i in s.sensor_ids]


@dataclass(frozen=True)
class Plan:
    """The fleet's plan; every alive sensor is on some stop, in ``abandoned`` or in ``collected``
    (:func:`check_plan` checks it against its scenario).

    Raises ValueError (``"field: why"``) when a field is of the wrong type or out of its range."""

    plan_id: int
    scenario_name: str
    mode: str
    algorithm: str
    seed: int
    settings: dict
    uavs: list[UavPlan]
    abandoned: dict[int, str]
    metrics: dict = field(default_factory=dict)
    history: list[dict] = field(default_factory=list)
    collected: list[int] = field(default_factory=list)
    start_time_s: float = 0.0
    groups: dict[str, list[int]] = field(default_factory=dict)  # uav id -> sensor ids of its SN-group
    note: str = ""  # why the plan is less than a search result, e.g. the time limit ran out first
    unvisited: list[dict] = field(default_factory=list)  # {"x", "y", "sensor_ids"} of each CP on no route

    def __post_init__(self) -> None:
        check_integer("plan_id", self.plan_id, 0, UINT32_MAX)
        for key in ("scenario_name", "mode", "algorithm", "note"):
            check_type(key, getattr(self, key), str)
        check_integer("seed", self.seed)
        for key in ("settings", "abandoned", "metrics", "groups"):
            check_type(key, getattr(self, key), dict)
        check_items("uavs", self.uavs, UavPlan)
        check_unique("uavs", [u.uav_id for u in self.uavs])
        for i, reason in self.abandoned.items():
            check_integer("abandoned", i, 0, UINT32_MAX)
            check_type(f"abandoned[{i}]", reason, str)
        check_items("history", self.history, dict)
        check_items("unvisited", self.unvisited, dict)
        check_ids("collected", self.collected, UINT32_MAX)
        check_number("start_time_s", self.start_time_s)

    def uav(self, uav_id: str) -> UavPlan:
        """The plan of UAV ``uav_id`` (KeyError if none)."""
        return {u.uav_id: u for u in self.uavs}[uav_id]

    @property
    def generations_run(self) -> int:
        """Generations the search ran (its history's last record; 0 = the start only)."""
        return int(self.history[-1]["generation"]) if self.history else 0

    @property
    def visited_sensors(self) -> list[int]:
        """Sensors this plan reads, over all UAVs."""
        return [i for u in self.uavs for i in u.sensor_ids]


def uav_plan_from_route(uav: Uav, stops: list[Stop], start: tuple[float, float], dock: tuple[float, float],
                        duration_s: float, distance_m: float, time_difference_s: float | None,
                        alive: bool = True) -> UavPlan:
    """The :class:`UavPlan` of a route known only by its stops and figures (a published route):
    landing ``t0_s / 2``; take-off what ``duration_s`` leaves after flying ``distance_m``, the
    hovers and the landing; budget ``duration_s + time_difference_s`` (Table 1's T_diff = budget
    - duration), the UAV's own without it. A dead UAV's are all 0."""
    landing = uav.t0_s / 2 if alive else 0.0
    hover = sum(s.departure_s - s.arrival_s for s in stops)
    takeoff = max(0.0, duration_s - distance_m / uav.speed_mps - hover - landing) if alive else 0.0
    budget = (uav.budget_s if time_difference_s is None else time_difference_s + duration_s) if alive else 0.0
    return UavPlan(uav.id, stops, start[0], start[1], dock[0], dock[1], uav.speed_mps, takeoff, landing, budget,
                   alive=alive)


def start_time_of(uavs: list[UavPlan]) -> float | None:
    """The mission time a plan of ``uavs`` starts at: the first route with a stop arrives there
    after its take-off and first leg; None when no route has a stop."""
    u = next((u for u in uavs if u.stops), None)
    if u is None:
        return None
    first = u.stops[0]
    return first.arrival_s - u.takeoff_s - math.dist((u.start_x, u.start_y), (first.x, first.y)) / u.speed_mps


def plan_to_json(plan: Plan, indent: int | None = 1) -> str:
    """The plan as JSON text (see the module docstring). Encoded without ``dataclasses.asdict``'s deep
    copy (four fifths of the time of a 5,000-sensor plan); JSON writes the int keys as strings."""
    return json.dumps(plan, indent=indent, default=_fields)


def _fields(obj: object) -> dict:
    """A dataclass's fields by name, for :func:`json.dumps` (no copy)."""
    if not is_dataclass(obj):
        raise TypeError(f"plan_to_json: cannot encode {type(obj).__name__}")
    return {f.name: getattr(obj, f.name) for f in fields(obj)}


def plan_from_json(text: str) -> Plan:
    """Read a plan written by :func:`plan_to_json`."""
    d = json.loads(text)
    uavs = [UavPlan(**{**u, "stops": [Stop(**s) for s in u["stops"]]}) for u in d.pop("uavs")]
    abandoned = {int(k): v for k, v in d.pop("abandoned").items()}
    return Plan(**d, uavs=uavs, abandoned=abandoned)


def check_plan(scenario: Scenario, plan: Plan, tolerance: float = TIME_TOLERANCE) -> list[str]:
    """Every reason ``plan`` is not a valid plan of ``scenario`` (empty when valid): sensor
    coverage, link range, hover times, the timing chain, each UAV's battery budget, and no leg
    into a no-fly zone or out of the geofence."""
    errors: list[str] = []
    known = {s.id: s for s in scenario.sensors}
    where: dict[int, str] = {}
    for u in plan.uavs:
        if not u.alive and u.stops:
            errors.append(f"{u.uav_id}: dead UAV has stops")
        for s in u.stops:
            for i in s.sensor_ids:
                if i in where:
                    errors.append(f"sensor {i}: on {u.uav_id} and on {where[i]}")
                where[i] = u.uav_id
    for i, reason in plan.abandoned.items():
        if i in where:
            errors.append(f"sensor {i}: abandoned ({reason}) but on {where[i]}")
        where.setdefault(i, "abandoned")
    for i in plan.collected:
        if i in where and where[i] != "abandoned":
            errors.append(f"sensor {i}: already collected but on {where[i]}")
        where.setdefault(i, "collected")
    for i in where:
        if i not in known:
            errors.append(f"sensor {i}: not in scenario {scenario.name!r}")
    for s in scenario.sensors:
        if s.alive and s.id not in where:
            errors.append(f"sensor {s.id}: neither visited nor abandoned")
        if not s.alive and where.get(s.id) not in ("abandoned", "collected"):
            errors.append(f"sensor {s.id}: dead but " + (f"visited by {where[s.id]}" if s.id in where
                                                           else "not abandoned"))
    for u in plan.uavs:
        if u.alive:
            errors.extend(_check_timing(scenario, plan, u, known, tolerance))
            errors.extend(_check_airspace(scenario, u))
    return errors


def _check_airspace(scenario: Scenario, u: UavPlan) -> list[str]:
    """A leg that enters a no-fly zone or leaves the geofence (the margins are the planner's)."""
    airspace = scenario.airspace
    if airspace.empty or not u.stops:
        return []
    pts = [(u.start_x, u.start_y), *((s.x, s.y) for s in u.stops), (u.dock_x, u.dock_y)]
    legs = shapely.linestrings([[p, q] for p, q in zip(pts, pts[1:])])
    errors = []
    for i, z in enumerate(airspace.no_fly):
        for n in np.flatnonzero(shapely.intersects(z.shape, legs)):
            errors.append(f"{u.uav_id}: leg {n} crosses no_fly[{i}]")
    if airspace.fence is not None:
        for n in np.flatnonzero(~shapely.covers(airspace.fence, legs)):
            errors.append(f"{u.uav_id}: leg {n} leaves the geofence")
    return errors


def _check_timing(scenario: Scenario, plan: Plan, u: UavPlan, known: dict, tol: float) -> list[str]:
    errors: list[str] = []
    t = plan.start_time_s + u.takeoff_s
    pos = (u.start_x, u.start_y)
    for n, s in enumerate(u.stops):
        t += math.dist(pos, (s.x, s.y)) / u.speed_mps
        if abs(s.arrival_s - t) > tol * max(1.0, abs(t)):
            errors.append(f"{u.uav_id}: stop {n} arrives at {s.arrival_s:.3f}, expected {t:.3f}")
        sensors = [known[i] for i in s.sensor_ids if i in known]
        hover = scenario.hover.hover_time(sensors)
        if abs(s.departure_s - s.arrival_s - hover) > tol * max(1.0, hover):
            errors.append(f"{u.uav_id}: stop {n} hovers {s.departure_s - s.arrival_s:.3f} s, needs {hover:.3f} s")
        for x in sensors:
            if math.dist((x.x, x.y), (s.x, s.y)) > scenario.link_range_m + tol:
                errors.append(f"{u.uav_id}: stop {n}: sensor {x.id} out of link range")
        t, pos = s.arrival_s + hover, (s.x, s.y)
    if u.duration_s > u.budget_s + tol * max(1.0, u.budget_s):
        errors.append(f"{u.uav_id}: duration {u.duration_s:.3f} s exceeds budget {u.budget_s:.3f} s")
    uav = {x.id: x for x in scenario.uavs}.get(u.uav_id)
    if uav is None:
        errors.append(f"{u.uav_id}: not in scenario {scenario.name!r}")
    elif u.budget_s > uav.budget_s + tol:
        errors.append(f"{u.uav_id}: budget {u.budget_s:.3f} s exceeds T_max - reserve = {uav.budget_s:.3f} s")
    return errors
