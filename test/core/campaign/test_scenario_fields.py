"""The campaign fields of the scenario format."""

import pytest

from uav_fleet_planner.core.campaign import CampaignSettings, SensorModel
from uav_fleet_planner.core.scenario import ScenarioError, scenario_from_dict, scenario_to_dict

from .conftest import TWO_SENSORS, make


def test_fields_are_read_and_written_back(two_sensors):
    """data_rate_Bps and energy_drain_per_h survive a round trip and drive the model."""
    again = scenario_from_dict(scenario_to_dict(two_sensors))
    assert again == two_sensors
    model = SensorModel.from_scenario(two_sensors, CampaignSettings())
    assert list(model.rate) == [1.0, 100.0]
    assert list(model.drain) == [0.0, 0.0]


def test_defaults_come_from_the_campaign():
    """Without the fields: rate = buffer / (fill_cycles * read_cycle), drain = the campaign's."""
    d = {**TWO_SENSORS, "sensors": [{"id": 1, "x": 10, "y": 10, "buffer_bytes": 36000, "read_cycle_s": 100}]}
    model = SensorModel.from_scenario(scenario_from_dict(d), CampaignSettings(fill_cycles=9, energy_drain_per_h=0.36))
    assert model.rate[0] == pytest.approx(40.0)
    assert model.drain[0] == pytest.approx(1e-4)


def test_max_age_is_read_written_back_and_defaults_to_read_cycles():
    """max_age_s survives a round trip; without it a sensor may wait max_age_cycles read cycles."""
    scenario = make(sensor_0={"max_age_s": 7200})
    assert scenario_from_dict(scenario_to_dict(scenario)) == scenario
    model = SensorModel.from_scenario(scenario, CampaignSettings(max_age_cycles=3))
    assert model.max_age[0] == 7200.0
    assert model.max_age[1] == 3 * scenario.sensors[1].read_cycle_s
    with pytest.raises(ScenarioError, match=r"sensors\[0\]\.max_age_s"):
        make(sensor_0={"max_age_s": 0})


def test_bad_values_name_the_field():
    """A negative rate, a drain above 1 per hour: ScenarioError naming the field."""
    with pytest.raises(ScenarioError, match=r"sensors\[0\]\.data_rate_Bps"):
        make(sensor_0={"data_rate_Bps": -1})
    with pytest.raises(ScenarioError, match=r"sensors\[1\]\.energy_drain_per_h"):
        make(sensor_1={"energy_drain_per_h": 2})
