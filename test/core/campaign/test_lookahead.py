"""The look-ahead against the myopic planner on the smallest instance that tells them apart."""

import numpy as np

from uav_fleet_planner.core.campaign import CampaignSettings, Method, NetworkState, SensorModel, run_campaign
from uav_fleet_planner.core.campaign.lookahead import lookahead_prizes

SETTINGS = CampaignSettings(horizon_s=1.0, recharge_s=100.0, generations=2, population=4)


def first_sortie_reads(scenario, method):
    return run_campaign(scenario, SETTINGS, method).sorties[0].plan.visited_sensors


def test_lookahead_reads_the_sensor_about_to_overflow(two_sensors):
    """Sensor 2 (priority 1, full in 100 s) beats sensor 1 (priority 100, can wait) for the
    look-ahead; the myopic planner reads sensor 1, whose static priority is higher."""
    assert two_sensors.sensor(1).rho > two_sensors.sensor(2).rho
    assert first_sortie_reads(two_sensors, Method.LOOKAHEAD) == [2]
    assert first_sortie_reads(two_sensors, Method.MYOPIC) == [1]


def test_a_sensor_that_can_wait_gets_no_prize(two_sensors):
    """Sensor 1 stays far from full over the look-ahead window: prize 0; sensor 2's prize is the
    bytes the deferral would lose."""
    model = SensorModel.from_scenario(two_sensors, SETTINGS)
    prizes = lookahead_prizes(two_sensors, model, NetworkState.initial(two_sensors), SETTINGS, (500.0, 500.0))
    assert prizes[0] == 0.0
    assert prizes[1] > 10_000
    assert np.all(np.isfinite(prizes))
