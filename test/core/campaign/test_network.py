"""Sensors in time: overflow, death, reads of the buffer at the read time, data age, freshness."""

import numpy as np
import pytest

from uav_fleet_planner.core.campaign import CampaignSettings, NetworkState, SensorModel
from uav_fleet_planner.core.campaign.network import grow, read
from uav_fleet_planner.core.campaign.order import overflow_onset

from .conftest import make


def one_sensor(**fields):
    scenario = make(sensor_0={"buffer_bytes": 1000, "buffer_fill": 0.4, "data_rate_Bps": 10, **fields})
    model = SensorModel.from_scenario(scenario, CampaignSettings())
    return model, NetworkState.initial(scenario, max_age=model.max_age)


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
    assert read(dead, 0)[1] == 0.0


def test_a_sensor_without_energy_is_dead_from_the_start():
    """Residual energy 0 at the start: dead, never read."""
    _, state = one_sensor(residual_energy=0.0)
    assert not state.alive[0] and state.dead_at_start[0]


def test_a_read_at_t_uploads_the_buffer_at_t():
    """400 bytes at the launch, 10 B/s, read at 30 s: the 700 bytes waiting then are uploaded; the
    age restarts at the read (500 s old before it)."""
    model, state = one_sensor(last_read_s=500)
    assert state.time_s - state.fresh_s[0] == pytest.approx(500.0)
    state, got = read(grow(model, state, 30.0), 0)
    assert got == pytest.approx(700.0) and state.collected[0] == pytest.approx(700.0)
    assert state.level[0] == 0.0
    assert state.time_s - state.fresh_s[0] == 0.0
    assert np.isclose(grow(model, state, 40.0).worst_age_s[0], 530.0)


def test_data_arriving_after_the_read_waits_for_the_next_one():
    """Read at 30 s, again at 80 s: the second read uploads the 500 bytes produced in between."""
    model, state = one_sensor()
    state, first = read(grow(model, state, 30.0), 0)
    later = grow(model, state, 80.0)
    assert later.level[0] == pytest.approx(500.0) and later.collected[0] == pytest.approx(first)
    later, second = read(later, 0)
    assert second == pytest.approx(500.0)
    assert later.collected[0] == pytest.approx(700.0 + 500.0)


def test_an_overflow_before_the_read_is_counted():
    """Full at 60 s, read at 90 s: 300 bytes lost in one event, the full buffer uploaded; the buffer
    then fills again from empty."""
    model, state = one_sensor()
    state, got = read(grow(model, state, 90.0), 0)
    assert state.overflow[0] == pytest.approx(300.0) and state.overflow_events[0] == 1
    assert got == pytest.approx(1000.0)
    again = grow(model, state, 150.0)
    assert again.overflow[0] == pytest.approx(300.0) and again.level[0] == pytest.approx(600.0)


def test_a_read_uploads_at_most_what_the_uav_reported():
    """The ledger says 250 bytes were uploaded at 30 s: 450 of the 700 stay in the buffer."""
    model, state = one_sensor()
    state, got = read(grow(model, state, 30.0), 0, 250.0)
    assert got == pytest.approx(250.0) and state.level[0] == pytest.approx(450.0)


def test_data_older_than_max_age_is_one_age_violation():
    """max_age 100 s, last read 40 s before the start: stale from 60 s on (one violation, however
    long); a read makes it fresh, and staleness again 100 s later is a second violation."""
    model, state = one_sensor(last_read_s=40, max_age_s=100)
    assert not grow(model, state, 59.0).stale[0]
    late = grow(model, grow(model, state, 61.0), 90.0)
    assert late.stale[0] and late.age_violations[0] == 1
    fresh, _ = read(late, 0)
    assert not fresh.stale[0]
    assert grow(model, fresh, 189.0).age_violations[0] == 1
    assert grow(model, fresh, 191.0).age_violations[0] == 2


def test_a_sensor_past_max_age_at_the_start_counts_once():
    """Last read 500 s before the start with max_age 100 s: one violation from the start on."""
    scenario = make(sensor_0={"last_read_s": 500, "max_age_s": 100})
    model = SensorModel.from_scenario(scenario, CampaignSettings())
    state = NetworkState.initial(scenario, max_age=model.max_age)
    assert state.stale[0] and state.age_violations[0] == 1
    assert grow(model, state, 1000.0).age_violations[0] == 1
