"""Turn points around a no-fly zone on the kinematic simulator: flown through, never hovered at."""

from __future__ import annotations

import math

import pytest

from uav_fleet_planner.backends.sensor_field import SensorField, SimulatedSensor
from uav_fleet_planner.backends.sim import SimBackend
from uav_fleet_planner.core.plan import TURN_POINT_CP_ID
from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint, VehicleState

S = VehicleState


def test_turn_point_is_flown_through_en_route():
    field = SensorField([SimulatedSensor(1, 100, 100, 1000)], link_range_m=20, link_rate_Bps=100, hello_s=1)
    turn = FlightWaypoint(TURN_POINT_CP_ID, 100, 0, lat=0.0, lon=0.0, hover_s=0.0)
    cp = FlightWaypoint(0, 100, 100, lat=0.0, lon=0.0, hover_s=11.0, sensor_ids=(1,))
    assert turn.pass_through and not cp.pass_through
    sim = SimBackend("uav1", 0, 0, speed_mps=10, endurance_s=1000, reserve_s=0, takeoff_landing_s=20,
                     sensor_field=field)
    sim.load_route(FlightRoute("uav1", 1, (turn, cp), 0.0, 0.0, 45.0, 7.0, altitude_m=30.0), 0.0)
    sim.start(0.0)
    # climb 0..10, 100 m east to the turn point (arrive 20), 100 m north to the collection point
    # (arrive 30), read sensor 1 (1 s hello + 10 s) -> leave 41
    s = sim.step(20.5)
    assert s.state == S.EN_ROUTE and s.current_waypoint == 1 and (s.x, s.y) == pytest.approx((100, 5))
    s = sim.step(1000)
    assert s.state == S.LANDED and s.collected == [1]
    states = [st for _, st in sim.transitions]
    assert states == [S.TAKING_OFF, S.EN_ROUTE, S.COLLECTING, S.RETURNING, S.LANDED]
    times = [t for t, _ in sim.transitions]
    assert times[:4] == pytest.approx([0, 10, 30, 41])
    assert [u.sensor_id for u in sim.uploads] == [1]  # no hello at the turn point
    assert times[4] == pytest.approx(41 + math.hypot(100, 100) / 10 + 10)
