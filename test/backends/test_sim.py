"""The kinematic simulator backend and its sensor field, checked against hand computation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint, VehicleState
from uav_fleet_planner.backends.outcomes import Upload
from uav_fleet_planner.backends.sim import RESERVE_REACHED, Faults, SimBackend
from uav_fleet_planner.backends.sensor_field import SensorField, SimulatedSensor

S = VehicleState


def make_field() -> SensorField:
    # upload of a 1000-byte buffer: 1 s hello + 1000 / 100 = 11 s
    sensors = [
        SimulatedSensor(1, 100, 5, 1000),
        SimulatedSensor(2, 95, 0, 1000),
        SimulatedSensor(3, 100, 100, 1000, alive=False),
        SimulatedSensor(4, 100, 100, 500),
        SimulatedSensor(5, 50, 100, 1000),
        SimulatedSensor(6, 400, 0, 1000),
    ]
    return SensorField(sensors, link_range_m=20, link_rate_Bps=100, hello_s=1)


def wp(cp_id: int, x: float, y: float, *sensors: int) -> FlightWaypoint:
    return FlightWaypoint(cp_id, x, y, lat=0.0, lon=0.0, hover_s=0.0, sensor_ids=sensors)


def route(*waypoints: FlightWaypoint, plan_id: int = 1) -> FlightRoute:
    return FlightRoute("uav1", plan_id, waypoints, 0.0, 0.0, 45.0, 7.0, altitude_m=30.0)


TWO_WP = route(wp(0, 100, 0, 1, 2), wp(1, 100, 100, 3, 4))


def make_sim(endurance: float = 1000, reserve: float = 0, faults: Faults | None = None, field=None):
    return SimBackend("uav1", 0, 0, speed_mps=10, endurance_s=endurance, reserve_s=reserve,
                      takeoff_landing_s=20, sensor_field=field or make_field(), faults=faults)


def flown(sim: SimBackend, r: FlightRoute, t_start: float = 5.0) -> SimBackend:
    sim.load_route(r, 0.0)
    sim.start(t_start)
    return sim


def test_sensor_field_hello_upload_collect_kill():
    f = make_field()
    assert f.hello(1, 100, 0).data_bytes == 1000
    assert f.hello(1, 100, 0).distance_m == pytest.approx(5)
    assert f.upload_time(1) == pytest.approx(11)
    assert f.hello(3, 100, 100) is None and "dead" in f.refusal(3, 100, 100)
    assert f.hello(1, 0, 0) is None and "out of range" in f.refusal(1, 0, 0)
    assert f.hello(99, 0, 0) is None and "99 unknown" in f.refusal(99, 0, 0)
    assert f.collect(1) == 1000 and f.upload_time(1) == pytest.approx(1)
    f.kill(2)
    assert f.hello(2, 95, 0) is None
    with pytest.raises(ValueError, match="99"):
        f.upload_time(99)


def test_two_waypoint_route_flown_exactly():
    sim = flown(make_sim(), TWO_WP)
    # climb 5..15, 100 m at 10 m/s -> arrive 25, read 1 and 2 (11 s each) -> leave 47,
    # 100 m -> arrive 57, hello 3 (dead, 1 s) then read 4 (1 + 5 s) -> leave 64,
    # 141.42 m to the dock -> 78.142, descend 10 s -> landed 88.142
    s = sim.step(10)
    assert s.state == S.TAKING_OFF and (s.x, s.y, s.z) == pytest.approx((0, 0, 15))
    s = sim.step(20)
    assert s.state == S.EN_ROUTE and (s.x, s.y, s.z) == pytest.approx((50, 0, 30))
    assert s.current_waypoint == 0 and s.battery_s == pytest.approx(985)
    s = sim.step(30)
    assert s.state == S.COLLECTING and (s.x, s.y) == pytest.approx((100, 0)) and s.collected == []
    assert sim.step(36.5).collected == [1]
    assert sim.step(46.9).collected == [1]
    s = sim.step(50)
    assert s.state == S.EN_ROUTE and s.collected == [1, 2] and (s.x, s.y) == pytest.approx((100, 30))
    assert s.current_waypoint == 1
    s = sim.step(58.5)
    assert s.state == S.COLLECTING and "dead" in s.missed[3] and s.collected == [1, 2]
    hyp = math.hypot(100, 100) / 10
    s = sim.step(64 + hyp / 2)
    assert s.state == S.RETURNING and (s.x, s.y) == pytest.approx((50, 50))
    assert s.current_waypoint == -1 and s.detail == "route complete"
    s = sim.step(64 + hyp + 5)
    assert s.state == S.RETURNING and (s.x, s.y, s.z) == pytest.approx((0, 0, 15))
    s = sim.step(1000)
    assert s.state == S.LANDED and s.z == 0 and s.collected == [1, 2, 4] and set(s.missed) == {3}
    assert s.battery_s == pytest.approx(1000 - (64 + hyp + 10 - 5))
    assert s.battery_pct == pytest.approx(s.battery_s / 10)
    assert (s.lat, s.lon) == pytest.approx((45.0, 7.0))
    times = [t for t, _ in sim.transitions]
    states = [st for _, st in sim.transitions]
    assert states == [S.TAKING_OFF, S.EN_ROUTE, S.COLLECTING, S.EN_ROUTE, S.COLLECTING,
                      S.RETURNING, S.LANDED]
    assert times == pytest.approx([5, 15, 25, 47, 57, 64, 64 + hyp + 10])
    assert sim.uploads == [Upload(36, 1, True, 1000, 11), Upload(47, 2, True, 1000, 11),
                           Upload(58, 3, False, 0, 1, "sensor 3 dead"), Upload(64, 4, True, 500, 6)]


def test_hover_time_is_sum_of_upload_times():
    field = make_field()
    expected = field.upload_time(1) + field.upload_time(2)
    sim = flown(make_sim(field=field), route(wp(0, 100, 0, 1, 2)))
    sim.step(500)
    (t_in, _), (t_out, _) = [(t, st) for t, st in sim.transitions if st in (S.COLLECTING, S.RETURNING)]
    assert t_out - t_in == pytest.approx(expected) and expected == pytest.approx(22)
    assert field.upload_time(1) == pytest.approx(1)  # buffers emptied


def test_battery_reserve_triggers_return():
    sim = flown(make_sim(endurance=150, reserve=10), route(wp(0, 1000, 0, 6), wp(1, 0, 1000, 5)), 0)
    # after the climb (10 s) the margin is 140 - t - 10 - 10 - 10 t / 10 = 120 - 2 t -> t = 60
    s = sim.step(69.9)
    assert s.state == S.EN_ROUTE
    s = sim.step(71)
    assert s.state == S.RETURNING and s.detail == RESERVE_REACHED
    assert s.missed == {6: RESERVE_REACHED, 5: RESERVE_REACHED}
    assert (s.x, s.y) == pytest.approx((590, 0))
    s = sim.step(500)
    assert s.state == S.LANDED and s.battery_s == pytest.approx(10) and s.collected == []
    assert sim.transitions[-2][0] == pytest.approx(70)
    assert sim.transitions[-1][0] == pytest.approx(140)


def test_reserve_reached_mid_hover_aborts_the_upload():
    # arrive at 20 with battery 80 - 20 = 60; margin 60 - 10 (dock) - 10 (landing) - 30 = 10 s
    sim = flown(make_sim(endurance=80, reserve=30), route(wp(0, 100, 0, 1, 2)), 0)
    s = sim.step(200)
    assert s.collected == [] and s.missed == {1: RESERVE_REACHED, 2: RESERVE_REACHED}
    assert sim.uploads == [Upload(30, 1, False, 0, pytest.approx(10), RESERVE_REACHED)]
    assert [st for _, st in sim.transitions][-3:] == [S.COLLECTING, S.RETURNING, S.LANDED]
    assert sim.transitions[-2][0] == pytest.approx(30)  # 20 + 10
    assert s.battery_s == pytest.approx(30)


def test_failure_stops_collection():
    # fault times count from start(): started at 5, fails at 30 while reading sensor 1 (25..36)
    sim = flown(make_sim(faults=Faults(fail_at_s=25)), TWO_WP, 5)
    assert sim.step(29.9).state == S.COLLECTING
    s = sim.step(30.1)
    assert s.state == S.FAILED and "failure injected" in s.detail
    assert s.collected == [] and set(s.missed) == {1, 2, 3, 4}
    s2 = sim.step(1000)
    assert s2.state == S.FAILED and (s2.x, s2.y, s2.z, s2.battery_s) == (s.x, s.y, s.z, s.battery_s)
    assert s2.battery_s == pytest.approx(1000 - 25) and s2.collected == []
    sim.return_to_dock(1001, "recall")
    assert sim.step(1002).state == S.FAILED


def test_battery_fault_forces_return_and_link_loss_flags_status():
    faults = Faults(battery_fault_at_s=20, battery_fault_drop_pct=96, link_lost_at_s=30)
    sim = flown(make_sim(faults=faults), TWO_WP, 0)
    # at 20 s: (100, 0) hovering, battery 1000 - 20 - 960 = 20 <= 10 + 10 -> return
    s = sim.step(21)
    assert sim.link_ok and s.state == S.RETURNING and s.detail == RESERVE_REACHED
    assert s.battery_pct == pytest.approx(1.9)
    s = sim.step(31)
    assert not sim.link_ok and s.detail == "link lost" and s.state == S.RETURNING
    sim.load_route(route(wp(5, 50, 100, 5)), 31)  # unheard
    s = sim.step(45)
    assert s.state == S.LANDED and (s.x, s.y) == (0, 0) and 5 not in s.missed


def test_big_step_equals_many_small_steps():
    faults = Faults(battery_fault_at_s=50, battery_fault_drop_pct=70)
    r = route(wp(0, 100, 0, 1, 2), wp(1, 100, 100, 3, 4), wp(2, 400, 0, 6), wp(3, 50, 100, 5))
    big = flown(make_sim(endurance=400, reserve=20, faults=faults), r, 3)
    small = flown(make_sim(endurance=400, reserve=20, faults=faults), r, 3)
    rng = np.random.default_rng(7)
    t = 3.0
    while t < 400:
        t += float(rng.uniform(0.01, 2.0))
        small.step(t)
    a, b = big.step(t), small.step(t)
    assert a.state == b.state == S.LANDED
    assert (a.x, a.y, a.z, a.battery_s) == pytest.approx((b.x, b.y, b.z, b.battery_s), abs=1e-6)
    assert a.collected == b.collected and a.missed == b.missed and len(a.collected) >= 2
    assert [st for _, st in big.transitions] == [st for _, st in small.transitions]
    assert [t for t, _ in big.transitions] == pytest.approx([t for t, _ in small.transitions])


def test_reroute_mid_flight():
    field = make_field()
    sim = flown(make_sim(field=field), route(wp(0, 100, 0, 1, 2), wp(1, 100, 100, 3, 4)), 5)
    s = sim.step(37)  # sensor 1 read (25..36), sensor 2 in progress
    assert s.collected == [1] and s.state == S.COLLECTING
    sim.load_route(route(wp(7, 100, 50), wp(8, 100, 0, 1, 2), plan_id=2), 37)
    s = sim.step(39)
    assert s.state == S.EN_ROUTE and (s.x, s.y) == pytest.approx((100, 20)) and s.current_waypoint == 0
    # cp 7 (no sensors) at 42, back at (100, 0) at 47; sensor 1 skipped, 2 read again in 11 s
    s = sim.step(57.9)
    assert s.state == S.COLLECTING and s.collected == [1] and s.current_waypoint == 1
    s = sim.step(58.1)
    assert s.state == S.RETURNING and s.collected == [1, 2] and s.missed == {}
    assert [(u.sensor_id, u.ok, u.reason) for u in sim.uploads] == [
        (1, True, ""), (2, False, "interrupted by route 2"), (2, True, "")]
    assert sim.uploads[1].upload_s == pytest.approx(1) and sim.uploads[1].t == 37
    # dock at 68; a route arriving during the landing (z = 15 at 73) climbs back up first
    sim.load_route(route(wp(9, 0, 10), plan_id=3), 73)
    s = sim.step(75)
    assert s.state == S.TAKING_OFF and s.z == pytest.approx(21)
    s = sim.step(200)
    # climb to 78, 1 s to cp 9, 1 s back, 10 s down
    assert s.state == S.LANDED and sim.transitions[-1][0] == pytest.approx(90)


def test_denials_and_return_order():
    sim = make_sim()
    sim.start(0)
    assert sim.step(1).state == S.IDLE and "no route" in sim.step(1).detail
    sim = flown(make_sim(), TWO_WP, 0)
    sim.return_to_dock(20, "coordinator recall")
    s = sim.step(21)
    assert s.state == S.RETURNING and s.detail == "coordinator recall"
    assert s.missed == {1: "coordinator recall", 2: "coordinator recall",
                        3: "coordinator recall", 4: "coordinator recall"}
    s = sim.step(300)
    assert s.state == S.LANDED
    sim.load_route(route(wp(0, 50, 100, 5), plan_id=2), 300)
    s = sim.step(301)
    assert s.state == S.LANDED and "denied" in s.missed[5]


def test_geodetic_origin():
    sim = SimBackend("uav1", 0, 0, 10, 1000, 0, 20, make_field(), origin=(45.0, 7.0, 100.0))
    assert math.isnan(make_sim().step(0).lat)
    s = sim.step(0)
    assert (s.lat, s.lon) == pytest.approx((45.0, 7.0))
    sim = SimBackend("uav1", 0, 1000, 10, 1000, 0, 20, make_field(), origin=(45.0, 7.0, 100.0))
    assert sim.step(0).lat == pytest.approx(45.0 + 1000 / 111_132, abs=1e-4)


def test_landing_on_the_last_second_of_battery_is_a_landing() -> None:
    import math

    from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint, VehicleState
    from uav_fleet_planner.backends.sim import SimBackend
    from uav_fleet_planner.backends.sensor_field import SensorField

    # out and back with an endurance of exactly t0 + 2 d / v: rounding must not turn it into a depletion
    x, y, v, t0 = 113.23223215251134, 735.7925208937722, 12.568850970651635, 27.787269961542584
    uav = SimBackend("u", 0.0, 0.0, speed_mps=v, endurance_s=t0 + 2 * math.hypot(x, y) / v, reserve_s=0.0,
                     takeoff_landing_s=t0, sensor_field=SensorField([], 50.0, 1000.0, 1.0))
    uav.load_route(FlightRoute("u", 0, (FlightWaypoint(1, x, y, 0.0, 0.0, 0.0),), 0.0, 0.0, 0.0, 0.0), 0.0)
    uav.start(0.0)
    status = uav.step(1e4)
    assert status.state == VehicleState.LANDED, status.detail
    assert 0.0 <= status.battery_s < 1e-6 and status.x == 0.0


@pytest.mark.parametrize("cut", [3.0, 16.0, 22.0, 30.0, 60.0])
def test_a_restored_snapshot_flies_on_exactly_as_the_original(cut):
    """snapshot() -> JSON -> restore() on a fresh vehicle (fresh sensor field) changes nothing that follows."""
    import json

    faults = Faults(battery_fault_at_s=40.0, battery_fault_drop_pct=10.0)
    original = flown(make_sim(faults=faults), TWO_WP)
    original.step(cut)
    copy = make_sim(faults=faults)
    copy.restore(json.loads(json.dumps(original.snapshot(), allow_nan=False)))
    for t in (cut + 0.5, cut + 7.0, 200.0, 400.0):
        a, b = original.step(t), copy.step(t)
        assert (a.state, a.x, a.y, a.z, a.battery_s, a.collected, a.missed) == \
               (b.state, b.x, b.y, b.z, b.battery_s, b.collected, b.missed), t
    assert copy.uploads == original.uploads and copy.transitions == original.transitions
    assert copy.step(400.0).state == S.LANDED


def test_hold_stands_the_vehicle_still_and_the_paused_upload_resumes():
    """Holding for 50 s mid-upload: same place and battery, the upload ends 50 s later."""
    sim = flown(make_sim(), TWO_WP)
    during = sim.step(30.0)  # climbed by 15, at wp 0 by 25: hovering from 25
    assert during.state == S.COLLECTING
    held = sim.hold(80.0)
    assert (held.x, held.y, held.state, held.battery_s) == (during.x, during.y, S.COLLECTING, during.battery_s)
    assert held.collected == []
    reference = flown(make_sim(), TWO_WP)
    assert sim.step(100.0).collected == reference.step(50.0).collected
    assert sim.uploads[0].t == pytest.approx(reference.uploads[0].t + 50.0)
    assert sim.step(100.0).battery_s == pytest.approx(reference.step(50.0).battery_s)
