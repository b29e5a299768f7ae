"""The airspace suite of the bench: the same scenario planned with and without no-fly zones.

:func:`with_zones` scatters seeded zones (polygons and circles) over a scenario's map, clear of
its dock and starts, and drops the sensors that fall inside one (the scenario without zones
keeps the same sensors, so both plans face the same network). :func:`airspace_rows` times the
distance matrix (with zones: the shortest allowed paths) and a whole first plan under the limit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..core.airspace import Airspace, NoFlyCircle, NoFlyPolygon
from ..core.collection_points import collection_points
from ..core.pipeline import PlannerSettings, build_problem, permitted_points, plan_mission
from ..core.scenario import Scenario
from ..core.search.settings import SearchSettings

#: Zone radius as a share of the map's side, and clearance kept around the dock and the starts (m).
ZONE_SIZE = (0.02, 0.05)
CLEAR_M = 50.0

HEADER = ["scenario", "zones", "nodes", "matrix s", "plan s", "limit s", "sensors read", "turn points"]


def with_zones(scenario: Scenario, count: int, seed: int) -> Scenario:
    """``scenario`` with ``count`` seeded no-fly zones, the sensors inside them dropped."""
    rng = np.random.default_rng(seed)
    side = min(scenario.x_max - scenario.x_min, scenario.y_max - scenario.y_min)
    keep = [(scenario.dock_x, scenario.dock_y), *((u.start_x, u.start_y) for u in scenario.uavs)]
    zones: list = []
    while len(zones) < count:
        cx, cy = rng.uniform(scenario.x_min, scenario.x_max), rng.uniform(scenario.y_min, scenario.y_max)
        r = float(rng.uniform(*ZONE_SIZE)) * side
        if any(math.dist((cx, cy), p) < 1.2 * r + CLEAR_M for p in keep):
            continue
        if rng.random() < 0.3:
            zones.append(NoFlyCircle(float(cx), float(cy), r))
            continue
        k = int(rng.integers(4, 9))
        angles = 2 * np.pi * (np.arange(k) + rng.uniform(0.1, 0.9, k)) / k
        radii = r * rng.uniform(0.5, 1.0, k)
        zones.append(NoFlyPolygon(tuple(zip((cx + radii * np.cos(angles)).tolist(),
                                            (cy + radii * np.sin(angles)).tolist()))))
    airspace = Airspace(None, tuple(zones))
    reasons = airspace.reasons(np.array([(s.x, s.y) for s in scenario.sensors]).reshape(-1, 2))
    sensors = tuple(s for s, why in zip(scenario.sensors, reasons) if why is None)
    return replace(scenario, sensors=sensors, airspace=airspace)


@dataclass(frozen=True)
class AirspaceRow:
    """One plan of the suite: the matrix's build time and the whole first plan's."""

    scenario: str
    zones: int
    nodes: int  # n + 2q of the routing problem
    matrix_s: float
    plan_s: float
    limit_s: float
    sensors_read: int
    turn_points: int

    def cells(self) -> list[str]:
        return [self.scenario, str(self.zones), str(self.nodes), f"{self.matrix_s:.3f}", f"{self.plan_s:.3f}",
                f"{self.limit_s:g}", str(self.sensors_read), str(self.turn_points)]


def airspace_rows(scenario: Scenario, count: int, seed: int, limit_s: float) -> list[AirspaceRow]:
    """The scenario with ``count`` zones and the same sensors without them, each: the distance
    matrix built once on its collection points, then a first plan under ``limit_s``."""
    zoned = with_zones(scenario, count, seed)
    settings = PlannerSettings(SearchSettings(seed=seed, time_limit=limit_s, generations=None))
    rows = []
    for sc, zones in ((replace(zoned, airspace=Airspace()), 0), (zoned, count)):
        cps, _ = permitted_points(sc, collection_points(sc, seed))
        t0 = time.perf_counter()
        problem = build_problem(sc, cps)
        _ = problem.extended_dist
        matrix_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        plan = plan_mission(sc, settings)
        plan_s = time.perf_counter() - t0
        rows.append(AirspaceRow(sc.name, zones, problem.n + 2 * problem.q, matrix_s, plan_s, limit_s,
                                len(plan.visited_sensors), sum(s.turn_point for u in plan.uavs for s in u.stops)))
    return rows
