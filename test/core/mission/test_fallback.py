"""The coordinator's local re-plan: collaborative, with the previous plan's algorithm and seed."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from uav_fleet_planner.core.mission.fallback import KERNELS, local_replan
from uav_fleet_planner.core.pipeline import PlannerSettings, plan_mission
from uav_fleet_planner.core.plan import check_plan
from uav_fleet_planner.core.replan import FleetState, UavState, updated_scenario
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.search.settings import Algorithm, Mode, SearchSettings

TINY = load_scenario(str(Path(__file__).parents[1] / "fixtures" / "tiny.yaml"))
STATE = FleetState(uavs=[UavState("uav_1", 100.0, 100.0, battery_s=450.0), UavState("uav_2", 900.0, 900.0, 500.0,
                                                                                     alive=False)],
                   collected=[1], time_s=60.0)


@pytest.fixture(scope="module")
def previous():
    return plan_mission(TINY, PlannerSettings(SearchSettings(mode=Mode.NON_COLLABORATIVE, algorithm=Algorithm.PAPER,
                                                             seed=11, population=8, generations=10)))


def test_the_survivor_takes_the_sensors_in_the_collaborative_mode_with_the_plans_seed(previous) -> None:
    KERNELS.wait()
    plan = local_replan(TINY, previous, STATE, time_limit_s=5.0)
    assert check_plan(updated_scenario(TINY, STATE), plan) == []
    assert plan.plan_id == previous.plan_id + 1 and not plan.uav("uav_2").alive
    assert (plan.mode, plan.algorithm, plan.seed) == (Mode.COLLABORATIVE, previous.algorithm, 11)
    assert plan.uav("uav_1").sensor_ids  # it takes over


def test_no_uav_left_is_a_value_error(previous) -> None:
    with pytest.raises(ValueError):
        local_replan(TINY, previous, replace(STATE, uavs=[UavState("uav_9", 0.0, 0.0, 100.0)]), time_limit_s=1.0)
