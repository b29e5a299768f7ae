"""Reads as they happened on a MAVLink vehicle: each read's time is the vehicle's own hover end
(from its mission progress and ``time_boot_ms``, mapped to the node clock), its hover the hold on
board, its bytes the sensor's data as the network said; against the emulator over loopback UDP."""

from __future__ import annotations

import time

import pytest

from uav_fleet_planner.backends.outcomes import UploadOutcomes
from uav_fleet_planner.backends.sensor_field import SimulatedSensor
from uav_fleet_planner.backends.vehicle_clock import VehicleClock
from uav_fleet_planner.core.vehicle import VehicleState as S

FAST = dict(time_scale=8.0, speed_mps=10.0, climb_mps=5.0, descent_mps=5.0, battery_drain_pct_s=0.2)
DONE = {S.LANDED, S.FAILED, S.LOST}
#: node time (here time.monotonic()) within which a read's end must match the vehicle's hover end:
#: GLOBAL_POSITION_INT streams at 5 Hz, the latest before MISSION_ITEM_REACHED stamps it
TOLERANCE_S = 0.3


def fly(b, timeout):
    """Step ``b`` on the monotonic clock until it is done; every status seen."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        seen.append(b.step(time.monotonic()))
        if seen[-1].state in DONE:
            break
        time.sleep(0.02)
    return seen


def test_the_vehicle_clock_maps_boot_time_at_the_observed_rate_and_restarts_on_a_new_boot():
    """Rate 1 until ``min_span_s`` of vehicle time, then node s per vehicle s since the boot; a
    boot time going backwards starts afresh; a repeated vehicle time is no new pair."""
    c = VehicleClock(min_span_s=10.0)
    assert c.to_node(5.0) is None
    c.observe(100.0, 1000.0)
    assert c.rate == 1.0 and c.to_node(99.0) == 999.0
    c.observe(120.0, 1005.0)  # a SITL at speed-up 4 on a wall clock
    c.observe(120.0, 1009.0)  # the same sample seen again later: ignored
    assert c.rate == pytest.approx(0.25) and c.to_node(116.0) == pytest.approx(1004.0)
    c.observe(3.0, 2000.0)  # rebooted
    assert c.rate == 1.0 and c.to_node(2.0) == 1999.0
    with pytest.raises(ValueError, match="min_span_s"):
        VehicleClock(0.0)


def test_each_read_is_timed_at_the_vehicles_hover_with_the_hold_and_the_networks_bytes(port, vehicle, backend, route):
    """Every sensor's read ends at the emulator's own hover end (mapped to the node clock) within
    one position sample, its hover is the hold on board at the observed rate, and its bytes are
    the network's (the proxy's size for a sensor the network never named); the outcomes the proxy
    publishes carry exactly these."""
    b = backend(port)
    emu = vehicle(port, **FAST)
    b.update_sensor(SimulatedSensor(100, 40.0, 0.0, 1234.0))
    b.update_sensor(SimulatedSensor(101, 40.0, 30.0, 0.0))  # read with nothing waiting
    b.load_route(route(hover_s=6.0), 0.0)
    b.start(0.0)
    last = fly(b, 40)[-1]
    assert last.state == S.LANDED and sorted(last.collected) == [100, 101, 102], last
    hovers = {seq: (start, end) for seq, start, end in emu.hovers}
    assert sorted(hovers) == [2, 3, 4]  # home, take-off, then the three waypoints
    rate = b._clock.rate
    assert rate == pytest.approx(1 / FAST["time_scale"], rel=0.05)  # the node (wall) s per vehicle s
    outcomes = UploadOutcomes({102: 500.0}).new(b, last, time.monotonic())
    by_sensor = {u.sensor_id: u for u in outcomes}
    for seq, sid in zip((2, 3, 4), (100, 101, 102)):
        start, end = hovers[seq]
        read = b.reads[(0, sid)]
        assert read.t == pytest.approx(emu.monotonic_of(end), abs=TOLERANCE_S), (sid, read, emu.monotonic_of(end))
        assert read.hover_s == pytest.approx((end - start) * rate, rel=0.1)  # the 6 s hold, in node seconds
        assert by_sensor[sid].t == read.t and by_sensor[sid].upload_s == read.hover_s
    assert [by_sensor[s].data_bytes for s in (100, 101, 102)] == [1234.0, 0.0, 500.0]
    assert all(u.ok for u in outcomes) and len(outcomes) == 3


def test_a_second_sortie_times_its_own_reads(port, vehicle, backend, route):
    """After a turnaround the same sensors are read again: the second sortie's reads are its own
    (keyed by sortie), later than the first's, each at that sortie's hover end."""
    b = backend(port, turnaround_battery_pct=0.0)  # ready at once on the dock
    emu = vehicle(port, **FAST)
    b.load_route(route(hover_s=3.0), 0.0)
    b.start(0.0)
    assert fly(b, 40)[-1].state == S.LANDED
    first = len(emu.hovers)
    b.load_route(route(plan_id=2, hover_s=3.0), 0.0)
    b.start(0.0)
    last = fly(b, 60)[-1]
    assert last.state == S.LANDED and last.sortie == 1 and sorted(last.collected) == [100, 101, 102], last
    second = {seq: end for seq, _, end in emu.hovers[first:]}
    for seq, sid in zip((2, 3, 4), (100, 101, 102)):
        assert b.reads[(1, sid)].t > b.reads[(0, sid)].t
        assert b.reads[(1, sid)].t == pytest.approx(emu.monotonic_of(second[seq]), abs=TOLERANCE_S)
