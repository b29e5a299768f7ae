"""The paper's setting as a built-in scenario: 128 sensors over 3.4 km x 3.4 km of Mount Dandenong.

Sensors are scattered non-uniformly: four regions of unequal size (12, 48, 18 and 50 sensors, as
the SN-groups the paper's UAVs meet), each a few Gaussian blobs. The priority inputs are drawn so
that the derived priority ``rho`` (:func:`.scenario.derived_priority`) is uniform on [1, 100]: a
target ``u ~ U(0, 1)`` is drawn, the overdue-ness, energy use and buffer fill scatter around it,
and the data priority is solved for so that ``rho = 1 + 99 u``. Four UAVs start near the four
corners and land at one dock in the middle, with ``T_max`` = 3600 s.

Hover time (data volume / link rate) and speed are calibrated so that the collaborative planner
nearly covers the network and the non-collaborative one leaves about a fifth behind, as in Table 1
(126/128 and 99/128). The generator's output is shipped as ``DEFAULT_SCENARIO_PATH``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .scenario import PRIORITY_WEIGHTS, HoverModel, Scenario, Sensor, Uav, load_scenario, save_scenario

DEFAULT_SEED = 128


def _shipped_path(name: str = "mount_dandenong_128.yaml") -> Path:
    """``config/scenarios/<name>`` of the source tree, else of the installed ``share/uav_fleet_planner``."""
    here = Path(__file__).resolve()
    tree = here.parents[2] / "config" / "scenarios" / name
    installed = (p / "share" / "uav_fleet_planner" / "config" / "scenarios" / name for p in here.parents)
    return tree if tree.exists() else next((p for p in installed if p.exists()), tree)


#: The shipped copy of ``default_scenario(DEFAULT_SEED)``.
DEFAULT_SCENARIO_PATH = _shipped_path()

#: 37 deg 49' 40" S, 145 deg 21' 09" E: the south-west corner of the map (local ENU origin).
ORIGIN_LAT = -(37 + 49 / 60 + 40 / 3600)
ORIGIN_LON = 145 + 21 / 60 + 9 / 3600
SIZE_M = 3400.0
#: (centre x, centre y, sensors, blobs, buffer scale) of the four regions.
REGIONS = ((800.0, 900.0, 12, 2, 0.6), (2500.0, 950.0, 48, 5, 1.2), (800.0, 2500.0, 18, 2, 0.6),
           (2500.0, 2450.0, 50, 5, 1.2))
STARTS = ((150.0, 150.0), (3250.0, 150.0), (150.0, 3250.0), (3250.0, 3250.0))
DOCK = (2100.0, 1700.0)
READ_CYCLES_S = (900.0, 1800.0, 3600.0, 7200.0)
BUFFER_BYTES = (8.0e6, 16.0e6, 32.0e6)
LINK_RATE_BPS = 105_000.0
HELLO_S = 5.0
SPEED_MPS = 10.0


def default_scenario(seed: int = DEFAULT_SEED) -> Scenario:
    """The 128-sensor Mount Dandenong scenario generated from ``seed``."""
    rng = np.random.default_rng(seed)
    xy, scale = _positions(rng)
    sensors = tuple(_sensor(i + 1, x, y, b, rng) for i, ((x, y), b) in enumerate(zip(xy, scale)))
    uavs = tuple(Uav(f"uav_{k + 1}", sx, sy, speed_mps=SPEED_MPS, endurance_s=3600.0, reserve_s=0.0,
                     t0_s=30.0, altitude_m=40.0) for k, (sx, sy) in enumerate(STARTS))
    return Scenario(
        name="mount_dandenong_128", x_min=0.0, x_max=SIZE_M, y_min=0.0, y_max=SIZE_M,
        origin_lat=round(ORIGIN_LAT, 7), origin_lon=round(ORIGIN_LON, 7), origin_alt=400.0,
        dock_x=DOCK[0], dock_y=DOCK[1], uavs=uavs, sensors=sensors,
        hover=HoverModel(link_rate_Bps=LINK_RATE_BPS, hello_s=HELLO_S), link_range_m=80.0,
    )


def _positions(rng: np.random.Generator) -> tuple[np.ndarray, list[float]]:
    """Sensor positions of every region (around blob centres of unequal weight, clipped to the
    map) and each sensor's buffer scale."""
    out, scale = [], []
    for cx, cy, n, blobs, buffer_scale in REGIONS:
        spread, sigma = (600.0, 120.0) if n > 30 else (200.0, 70.0)
        centres = np.column_stack([cx, cy]) + rng.uniform(-spread, spread, size=(blobs, 2))
        weights = rng.dirichlet(np.full(blobs, 2.0))
        which = rng.choice(blobs, size=n, p=weights)
        pts = centres[which] + rng.normal(0.0, sigma, size=(n, 2))
        out.append(np.clip(pts, 50.0, SIZE_M - 50.0))
        scale += [buffer_scale] * n
    return np.round(np.concatenate(out), 1), scale


def _sensor(sensor_id: int, x: float, y: float, buffer_scale: float, rng: np.random.Generator) -> Sensor:
    """A sensor whose derived priority is ``1 + 99 u`` for a fresh ``u ~ U(0, 1)``."""
    w = PRIORITY_WEIGHTS
    u = float(rng.uniform())
    while True:
        o, e, b = (float(v) for v in np.clip(u + rng.normal(0.0, 0.2, size=3), 0.0, 1.0))
        d = (u - w["overdue"] * o - w["energy"] * e - w["buffer"] * b) / w["data"]
        if 0.0 <= d <= 1.0:
            break
    cycle = float(rng.choice(READ_CYCLES_S))
    return Sensor(
        id=sensor_id, x=float(x), y=float(y), data_priority=round(1.0 + 99.0 * d, 4), read_cycle_s=cycle,
        residual_energy=round(1.0 - e, 4), last_read_s=round(2.0 * o * cycle, 2),
        buffer_bytes=float(round(buffer_scale * float(rng.choice(BUFFER_BYTES)))), buffer_fill=round(b, 4),
    )


def load_default_scenario() -> Scenario:
    """The shipped default scenario file."""
    return load_scenario(DEFAULT_SCENARIO_PATH)


def write_default_scenario(path: Path = DEFAULT_SCENARIO_PATH, seed: int = DEFAULT_SEED) -> None:
    """Write ``default_scenario(seed)`` to ``path`` (how the shipped file is made)."""
    save_scenario(default_scenario(seed), path, header=(
        f"The paper's setting (Mount Dandenong, 128 sensors, 4 UAVs), generated by\n"
        f"uav_fleet_planner.core.default_scenario.write_default_scenario(seed={seed}); do not edit by hand.\n"
        f"Format: config/scenarios/README.md"))


if __name__ == "__main__":
    write_default_scenario()
