"""A sim vehicle flies a campaign's sorties: landed, it takes the next route recharged."""

from dataclasses import replace

from uav_fleet_planner.core.vehicle import VehicleState as S

from .test_sim import flown, make_sim, route, wp


def test_landed_vehicle_takes_the_next_sortie_recharged():
    """After landing at the end of its route, a route with waypoints is the next sortie: full
    battery, only this sortie's reads in its status, and it flies once started."""
    sim = flown(make_sim(), route(wp(0, 100, 0, 1)), 0)
    first = sim.step(400)
    assert first.state == S.LANDED and first.collected == [1] and first.battery_s < 1000
    sim.field.update(replace(sim.field.sensor(1), data_bytes=1000.0))  # the buffer has filled again by the next launch
    sim.load_route(route(wp(0, 100, 0, 1), plan_id=2), 500)
    ready = sim.step(500)
    assert ready.state == S.IDLE and ready.battery_s == 1000 and ready.collected == []
    sim.start(500)
    again = sim.step(900)
    assert again.state == S.LANDED and again.collected == [1] and again.plan_id == 2
    assert sum(u.data_bytes for u in sim.uploads if u.ok) == 2000
