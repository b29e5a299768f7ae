"""The status checks of the core: only what cannot be true is refused, field by field."""

from __future__ import annotations

import math

import pytest

from uav_fleet_planner.core.inputs import StatusReading, battery_kept, check_status
from uav_fleet_planner.core.vehicle import VehicleState


def reading(**kw) -> StatusReading:
    values = dict(uav_id="uav_1", state=int(VehicleState.EN_ROUTE), x=10.0, y=20.0, z=30.0, battery_s=150.0)
    return StatusReading(**{**values, **kw})


def test_a_plausible_status_is_used_as_it_is() -> None:
    v = check_status(reading(), "uav_1", 200.0)
    assert v.used and v.battery_s == 150.0 and v.position_ok and v.missed_ok and not v.problems and not v.capped


@pytest.mark.parametrize("battery, planned, capped", [(0.0, 0.0, False), (200.0, 200.0, False),
                                                      (200.001, 200.0, True), (356.4, 200.0, True)])
def test_the_battery_up_to_the_endurance_and_above_it_is_accepted(battery, planned, capped) -> None:
    v = check_status(reading(battery_s=battery), "uav_1", 200.0)
    assert v.used and v.battery_s == planned and bool(v.capped) is capped and not v.problems
    if capped and battery == 356.4:
        assert v.capped == "uav_1 reports 356 s of battery, more than its endurance 200 s: planning with 200 s"


@pytest.mark.parametrize("battery", [-0.001, -5.0, math.nan, math.inf, -math.inf])
def test_a_battery_that_cannot_be_true_is_left_out_and_the_rest_used(battery) -> None:
    v = check_status(reading(battery_s=battery, sensors_collected=(1, 2)), "uav_1", 200.0, known_sensors=[1, 2])
    assert v.used and v.battery_s is None and v.position_ok and not v.unknown_sensors
    assert v.problems == (f"status of uav_1: battery {battery:g} s cannot be true",)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_a_non_finite_position_is_left_out_and_the_battery_used(axis) -> None:
    v = check_status(reading(**{axis: math.nan}), "uav_1", 200.0)
    assert v.used and not v.position_ok and v.battery_s == 150.0 and "is not finite" in v.problems[0]


def test_another_uavs_id_or_an_unknown_state_refuses_the_whole_status() -> None:
    assert check_status(reading(uav_id="uav_2"), "uav_1", 200.0).refused == "status for 'uav_2' on uav_1's topic"
    last = max(int(s) for s in VehicleState)
    assert check_status(reading(state=last), "uav_1", 200.0).used
    assert check_status(reading(state=last + 1), "uav_1", 200.0).refused == \
        f"status of uav_1: unknown state {last + 1}"


def test_missed_sensors_without_reasons_and_unknown_ids_are_left_out() -> None:
    v = check_status(reading(sensors_missed=(3, 4), missed_reasons=("out of range",)), "uav_1", 200.0)
    assert v.used and not v.missed_ok and v.battery_s == 150.0
    v = check_status(reading(sensors_collected=(1, 99), sensors_missed=(98,), missed_reasons=("x",)), "uav_1",
                     200.0, known_sensors=[1, 2])
    assert v.used and v.unknown_sensors == (98, 99) and v.missed_ok
    assert v.problems == ("status of uav_1: unknown sensor id(s) [98, 99]",)


def test_the_battery_kept_for_a_reading_that_cannot_be_true() -> None:
    assert battery_kept(None, 0.0, 5.0, True, 200.0) == 200.0
    assert battery_kept(120.0, 10.0, 14.0, True, 200.0) == 116.0
    assert battery_kept(120.0, 10.0, 14.0, False, 200.0) == 120.0
    assert battery_kept(2.0, 10.0, 14.0, True, 200.0) == 0.0
