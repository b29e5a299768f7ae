"""A second campaign network: 300 sensors, 6 UAVs, mixed read cycles and buffers, a far cluster.

Four regions around the dock (Gaussian blobs of unequal weight) and one cluster of
:data:`FAR_SENSORS` sensors about 4 km out, which a UAV reaches with a few hundred seconds of
flight each way. Each sensor draws its read cycle from :data:`READ_CYCLES_S`, its buffer from
:data:`BUFFER_BYTES`, its fill, energy and time since its last read at random (a few buffers
full, a few batteries low); data rates are left to the campaign's default (a buffer fills in
``fill_cycles`` read cycles). Six UAVs start around the map and land on the dock. The
generator's output is shipped as :data:`MIXED_NETWORK_PATH`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..default_scenario import ORIGIN_LAT, ORIGIN_LON, _shipped_path, save_shipped
from ..scenario import HoverModel, Scenario, Sensor, Uav

MIXED_SEED = 300
SIZE_M = 6000.0
DOCK = (2400.0, 2400.0)
#: (centre x, centre y, sensors, blobs) of the regions; the last is the far cluster.
REGIONS = ((1500.0, 1400.0, 70, 3), (3400.0, 1500.0, 60, 3), (1400.0, 3400.0, 60, 3), (3300.0, 3300.0, 80, 4),
           (5300.0, 5200.0, 30, 2))
FAR_SENSORS = REGIONS[-1][2]
STARTS = ((300.0, 300.0), (2400.0, 300.0), (4500.0, 300.0), (300.0, 4500.0), (2400.0, 4500.0), (4500.0, 4500.0))
READ_CYCLES_S = (900.0, 1800.0, 3600.0, 7200.0, 14400.0)
BUFFER_BYTES = (2.4e6, 4.8e6, 9.6e6, 19.2e6)

#: The shipped copy of ``mixed_network(MIXED_SEED)``.
MIXED_NETWORK_PATH = _shipped_path("mixed_300.yaml")


def mixed_network(seed: int = MIXED_SEED) -> Scenario:
    """The 300-sensor, 6-UAV network generated from ``seed``."""
    rng = np.random.default_rng(seed)
    sensors: list[Sensor] = []
    for cx, cy, n, blobs in REGIONS:
        centres = np.array([cx, cy]) + rng.uniform(-400.0, 400.0, size=(blobs, 2))
        which = rng.choice(blobs, size=n, p=rng.dirichlet(np.full(blobs, 2.0)))
        xy = np.clip(centres[which] + rng.normal(0.0, 130.0, size=(n, 2)), 50.0, SIZE_M - 50.0)
        for x, y in np.round(xy, 1):
            cycle = float(rng.choice(READ_CYCLES_S))
            sensors.append(Sensor(
                id=len(sensors) + 1, x=float(x), y=float(y), data_priority=round(float(rng.uniform(1.0, 100.0)), 4),
                read_cycle_s=cycle, residual_energy=round(float(rng.choice([rng.uniform(0.02, 0.2),
                                                                             rng.uniform(0.3, 1.0)], p=[0.1, 0.9])), 4),
                last_read_s=round(float(rng.uniform(0.0, 2.0 * cycle)), 2),
                buffer_bytes=float(rng.choice(BUFFER_BYTES)),
                buffer_fill=round(float(min(rng.uniform(0.0, 1.1), 1.0)), 4)))
    uavs = tuple(Uav(f"uav_{k + 1}", sx, sy, speed_mps=12.0, endurance_s=3600.0, reserve_s=0.0, t0_s=30.0,
                     altitude_m=40.0) for k, (sx, sy) in enumerate(STARTS))
    return Scenario(name="mixed_300", x_min=0.0, x_max=SIZE_M, y_min=0.0, y_max=SIZE_M,
                    origin_lat=round(ORIGIN_LAT, 7), origin_lon=round(ORIGIN_LON, 7), origin_alt=400.0,
                    dock_x=DOCK[0], dock_y=DOCK[1], uavs=uavs, sensors=tuple(sensors),
                    hover=HoverModel(link_rate_Bps=105_000.0, hello_s=5.0), link_range_m=80.0)


def write_mixed_network(path: Path = MIXED_NETWORK_PATH, seed: int = MIXED_SEED) -> None:
    """Write ``mixed_network(seed)`` to ``path`` (how the shipped file is made)."""
    save_shipped(mixed_network(seed), path, "A second campaign network (300 sensors, 6 UAVs, mixed read cycles "
                 "and buffers, a far cluster)", write_mixed_network, seed)


if __name__ == "__main__":
    write_mixed_network()
