"""Tiny campaign instances."""

from __future__ import annotations

import copy

import pytest

from uav_fleet_planner.core.scenario import Scenario, scenario_from_dict

#: One UAV on a dock between two sensors 400 m either side; its battery reaches only one of
#: them per sortie. Sensor 1 holds important data that can wait; sensor 2 unimportant data
#: about to overflow (100 s to full at 100 B/s).
TWO_SENSORS = {
    "name": "campaign_tiny",
    "bounds": {"x_min": 0, "x_max": 1000, "y_min": 0, "y_max": 1000},
    "origin": {"lat": -37.8277778, "lon": 145.3525, "alt": 400},
    "dock": {"x": 500, "y": 500},
    "link_range_m": 50,
    "hover": {"link_rate_Bps": 1000, "hello_s": 2},
    "uavs": [{"id": "uav_1", "start": {"x": 500, "y": 500}, "speed_mps": 10, "endurance_s": 250, "t0_s": 20}],
    "sensors": [
        {"id": 1, "x": 100, "y": 500, "buffer_bytes": 100000, "buffer_fill": 0.5, "data_priority": 100,
         "data_rate_Bps": 1, "energy_drain_per_h": 0},
        {"id": 2, "x": 900, "y": 500, "buffer_bytes": 100000, "buffer_fill": 0.9, "data_priority": 1,
         "data_rate_Bps": 100, "energy_drain_per_h": 0},
    ],
}


def make(**changes) -> Scenario:
    """:data:`TWO_SENSORS` with top-level ``changes`` and ``sensor_<i>={...}`` field updates."""
    d = copy.deepcopy(TWO_SENSORS)
    for key, value in changes.items():
        if key.startswith("sensor_"):
            d["sensors"][int(key[7:])].update(value)
        else:
            d[key] = value
    return scenario_from_dict(d)


@pytest.fixture
def two_sensors() -> Scenario:
    """The two-sensor campaign: one UAV, one sensor per sortie."""
    return make()
