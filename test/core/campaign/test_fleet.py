"""Fleet sizes and the smallest fleet that loses nothing."""

from uav_fleet_planner.core.campaign import CampaignSettings, Method
from uav_fleet_planner.core.campaign.fleet import fleet_of, smallest_fleet

from .conftest import make


def test_fleet_grows_with_copies_on_the_dock(two_sensors):
    """Three UAVs: the scenario's and two copies of it starting on the dock; one UAV: the first."""
    fleet = fleet_of(two_sensors, 3)
    assert [u.id for u in fleet.uavs] == ["uav_1", "uav_2", "uav_3"]
    assert (fleet.uavs[2].start_x, fleet.uavs[2].start_y) == (two_sensors.dock_x, two_sensors.dock_y)
    assert fleet.uavs[2].endurance_s == two_sensors.uavs[0].endurance_s
    assert fleet_of(fleet, 1).uavs == two_sensors.uavs


def test_smallest_fleet_that_loses_nothing():
    """Both sensors fill 50 kB at 100 B/s; one UAV reads one of them per sortie and each then
    overflows before its next turn; two lose nothing once their first sortie has landed."""
    fast = {"data_rate_Bps": 100, "buffer_fill": 0.2, "buffer_bytes": 50000}
    scenario = make(sensor_0=fast, sensor_1=fast)
    settings = CampaignSettings(horizon_s=3000.0, recharge_s=100.0, generations=2, population=4)
    assert smallest_fleet(scenario, settings, Method.LOOKAHEAD, max_uavs=3) == 2
    assert smallest_fleet(scenario, settings, Method.LOOKAHEAD, max_uavs=1) is None
