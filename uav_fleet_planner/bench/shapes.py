"""Scenario shapes of the anytime bench: five generators the planner was not tuned on.

Each takes a seed and returns a :class:`Scenario` whose fleet cannot collect every sensor, so
the collected priority tells the planners apart:

- ``uniform``: 256 sensors uniform over 5 km x 5 km, 6 UAVs from the central dock;
- ``clustered``: 512 sensors in tight clumps, 8 UAVs with a tight battery and a 120 s reserve;
- ``far_starts``: 64 sensors, 2 UAVs starting at opposite corners, dock in the middle;
- ``mixed_fleet``: 150 sensors, 5 UAVs of different speeds (6-15 m/s) and batteries (15-40 min);
- ``far_dock``: 200 sensors on 3 km x 3 km, the dock (and the UAVs' starts) about 6 km away.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..core.default_scenario import HELLO_S, LINK_RATE_BPS, ORIGIN_LAT, ORIGIN_LON
from ..core.scenario import HoverModel, Scenario, Sensor, Uav


def _scenario(name: str, xy: np.ndarray, uavs: list[Uav], dock: tuple[float, float],
              rng: np.random.Generator) -> Scenario:
    """Sensors at ``xy`` with priorities ~ U(1, 100) and half-full 8 MB buffers; bounds cover all."""
    sensors = tuple(Sensor(id=i + 1, x=float(x), y=float(y), buffer_bytes=8.0e6,
                           buffer_fill=float(rng.uniform(0.2, 0.8)), priority=float(rng.uniform(1.0, 100.0)))
                    for i, (x, y) in enumerate(xy))
    pts = np.vstack([xy, [dock], [(u.start_x, u.start_y) for u in uavs]])
    lo, hi = pts.min(axis=0) - 10.0, pts.max(axis=0) + 10.0
    return Scenario(name=name, x_min=float(lo[0]), x_max=float(hi[0]), y_min=float(lo[1]), y_max=float(hi[1]),
                    origin_lat=ORIGIN_LAT, origin_lon=ORIGIN_LON, origin_alt=0.0, dock_x=dock[0], dock_y=dock[1],
                    uavs=tuple(uavs), sensors=sensors,
                    hover=HoverModel(link_rate_Bps=LINK_RATE_BPS, hello_s=HELLO_S), link_range_m=100.0)


def _fleet(starts: list[tuple[float, float]], **kwargs) -> list[Uav]:
    return [Uav(id=f"uav_{k + 1}", start_x=x, start_y=y, **kwargs) for k, (x, y) in enumerate(starts)]


def uniform(seed: int) -> Scenario:
    """256 sensors uniform over 5 km, 6 UAVs (10 m/s, 30 min) from the central dock."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 5000.0, (256, 2))
    return _scenario(f"uniform_256x6-s{seed}", xy, _fleet([(2500.0, 2500.0)] * 6, endurance_s=1800.0),
                     (2500.0, 2500.0), rng)


def clustered(seed: int) -> Scenario:
    """512 sensors in 16 clumps (sigma 150 m) over 6 km, 8 UAVs (20 min, 120 s reserve)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(500.0, 5500.0, (16, 2))
    xy = centres[rng.integers(0, 16, 512)] + rng.normal(0.0, 150.0, (512, 2))
    return _scenario(f"clustered_512x8-s{seed}", xy,
                     _fleet([(3000.0, 3000.0)] * 8, endurance_s=1200.0, reserve_s=120.0), (3000.0, 3000.0), rng)


def far_starts(seed: int) -> Scenario:
    """64 sensors over 4 km, 2 UAVs (25 min) starting at opposite corners, dock in the middle."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 4000.0, (64, 2))
    return _scenario(f"far_starts_64x2-s{seed}", xy, _fleet([(0.0, 0.0), (4000.0, 4000.0)], endurance_s=1500.0),
                     (2000.0, 2000.0), rng)


def mixed_fleet(seed: int) -> Scenario:
    """150 sensors over 4 km, 5 UAVs of speeds 6-15 m/s and batteries 15-40 min."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 4000.0, (150, 2))
    speeds, endurance = (6.0, 8.0, 10.0, 12.0, 15.0), (2400.0, 900.0, 1800.0, 1200.0, 1500.0)
    uavs = [Uav(id=f"uav_{k + 1}", start_x=2000.0, start_y=2000.0, speed_mps=v, endurance_s=e, reserve_s=60.0)
            for k, (v, e) in enumerate(zip(speeds, endurance))]
    return _scenario(f"mixed_fleet_150x5-s{seed}", xy, uavs, (2000.0, 2000.0), rng)


def far_dock(seed: int) -> Scenario:
    """200 sensors on 3 km x 3 km, 4 UAVs (15 m/s, 40 min) from a dock about 6 km away."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 3000.0, (200, 2))
    dock = (1500.0, -4500.0)
    return _scenario(f"far_dock_200x4-s{seed}", xy, _fleet([dock] * 4, speed_mps=15.0, endurance_s=2400.0),
                     dock, rng)


#: Every shape by its name in the bench output.
SHAPES: dict[str, Callable[[int], Scenario]] = {
    "uniform": uniform,
    "clustered": clustered,
    "far_starts": far_starts,
    "mixed_fleet": mixed_fleet,
    "far_dock": far_dock,
}
