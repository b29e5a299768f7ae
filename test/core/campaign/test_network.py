"""Sensors in time: overflow, death, snapshot reads, data age."""

import numpy as np
import pytest

from uav_fleet_planner.core.campaign import CampaignSettings, NetworkState, SensorModel
from uav_fleet_planner.core.campaign.network import grow, read
from uav_fleet_planner.core.campaign.order import overflow_onset

from .conftest import make


def one_sensor(**fields):
    scenario = make(sensor_0={"buffer_bytes": 1000, "buffer_fill": 0.4, "data_rate_Bps": 10, **fields})
    return SensorModel.from_scenario(scenario, CampaignSettings()), NetworkState.initial(scenario)


def test_buffer_overflows_exactly_when_predicted():
    """400 of 1000 bytes at 10 B/s: predicted full at 60 s; nothing lost before, 10 B/s after, one event."""
    model, state = one_sensor()
    assert overflow_onset(state.level, model.rate, model.capacity)[0] == pytest.approx(60.0)
    at_full = grow(model, state, 60.0)
    assert at_full.level[0] == pytest.approx(1000.0) and at_full.overflow[0] == 0 and at_full.overflow_events[0] == 0
    later = grow(model, grow(model, at_full, 65.0), 70.0)
    assert later.overflow[0] == pytest.approx(100.0)
    assert later.overflow_events[0] == 1


def test_sensor_dies_when_its_energy_runs_out():
    """Energy 0.01 at 0.036 per hour lasts 1000 s; then production stops and the buffer is stranded."""
    model, state = one_sensor(residual_energy=0.01, energy_drain_per_h=0.036, data_rate_Bps=0.1)
    alive = grow(model, state, 999.0)
    assert alive.alive[0]
    dead = grow(model, alive, 2000.0)
    assert not dead.alive[0]
    assert dead.stranded[0] == pytest.approx(400.0 + 0.1 * 1000.0)
    assert read(dead, 0, 500.0, 1500.0)[1] == 0.0


def test_a_sensor_without_energy_is_dead_from_the_start():
    """Residual energy 0 at the start: dead, never read."""
    _, state = one_sensor(residual_energy=0.0)
    assert not state.alive[0] and state.dead_at_start[0]


def test_read_takes_the_launch_snapshot_and_resets_the_data_age():
    """Launch at 0 with 400 bytes, read at 30 s: 400 delivered, the 300 produced since stay; age = 30 s."""
    model, state = one_sensor(last_read_s=500)
    assert state.time_s - state.fresh_s[0] == pytest.approx(500.0)
    state, got = read(grow(model, state, 30.0), 0, 400.0, 0.0)
    assert got == pytest.approx(400.0)
    assert state.level[0] == pytest.approx(300.0)
    assert state.time_s - state.fresh_s[0] == pytest.approx(30.0)
    assert np.isclose(grow(model, state, 40.0).worst_age_s[0], 530.0)
