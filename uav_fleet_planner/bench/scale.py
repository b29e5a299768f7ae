"""The scale instance of the bench: thousands of sensors and tens of UAVs on a large map.

Sensors are scattered in Gaussian clumps over a square map sized so that the fleet can reach
about half of them; UAVs start spread over the map and land at one central dock. Generated
from a seed, like the built-in scenario, with the same hover model and priorities ~ U(1, 100).
"""

from __future__ import annotations

import numpy as np

from ..core.default_scenario import HELLO_S, LINK_RATE_BPS, ORIGIN_LAT, ORIGIN_LON
from ..core.scenario import HoverModel, Scenario, Sensor, Uav

#: Sensors per clump and clump spread (m).
CLUMP_SIZE = 33
CLUMP_SIGMA_M = 250.0


def large_scenario(n_sensors: int = 2000, n_uavs: int = 20, seed: int = 0, size_m: float = 12000.0) -> Scenario:
    """``n_sensors`` sensors and ``n_uavs`` UAVs (T_max 3600 s, 10 m/s) on a ``size_m`` square."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(500.0, size_m - 500.0, (max(1, n_sensors // CLUMP_SIZE), 2))
    xy = centres[rng.integers(0, len(centres), n_sensors)] + rng.normal(0.0, CLUMP_SIGMA_M, (n_sensors, 2))
    xy = np.clip(xy, 1.0, size_m - 1.0)
    sensors = tuple(Sensor(id=i + 1, x=float(x), y=float(y), buffer_bytes=8.0e6,
                           buffer_fill=float(rng.uniform(0.2, 0.8)), priority=float(rng.uniform(1.0, 100.0)))
                    for i, (x, y) in enumerate(xy))
    starts = rng.uniform(100.0, size_m - 100.0, (n_uavs, 2))
    uavs = tuple(Uav(id=f"uav_{k + 1}", start_x=float(x), start_y=float(y), speed_mps=10.0, endurance_s=3600.0,
                     reserve_s=60.0, t0_s=30.0) for k, (x, y) in enumerate(starts))
    return Scenario(name=f"scale_{n_sensors}x{n_uavs}", x_min=0.0, x_max=size_m, y_min=0.0, y_max=size_m,
                    origin_lat=ORIGIN_LAT, origin_lon=ORIGIN_LON, origin_alt=0.0, dock_x=size_m / 2,
                    dock_y=size_m / 2, uavs=uavs, sensors=sensors,
                    hover=HoverModel(link_rate_Bps=LINK_RATE_BPS, hello_s=HELLO_S), link_range_m=100.0)
