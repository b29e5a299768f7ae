"""A plan read back from its FleetPlan message is the plan (what a planner adopting another
node's plan, or the coordinator re-planning in the planner's place, starts from)."""

from __future__ import annotations

from pathlib import Path

import pytest

from builtin_interfaces.msg import Time
from uav_fleet_planner.core.pipeline import PlannerSettings, plan_mission
from uav_fleet_planner.core.plan import check_plan
from uav_fleet_planner.core.replan import replan, updated_scenario
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.plan_io import plan_from_msg

from ..core.test_replan import QUICK, _state

TINY = Path(__file__).parents[1] / "core" / "fixtures" / "tiny.yaml"


@pytest.mark.parametrize("replanned", [False, True], ids=["first plan", "re-plan with a dead UAV"])
def test_a_plan_from_its_message_has_the_same_routes_times_and_standing(replanned) -> None:
    """Stops, dead UAVs, abandoned and collected sensors come back exactly; take-off, landing and
    budget (derived from the route's duration and Table 1) to a microsecond; the plan checks."""
    scenario = load_scenario(TINY)
    settings = PlannerSettings(SearchSettings(**QUICK))
    plan = plan_mission(scenario, settings)
    if replanned:
        state = _state(battery=400.0)
        plan, scenario = replan(scenario, plan, state, settings), updated_scenario(scenario, state)
    back = plan_from_msg(itf.fleet_plan_msg(scenario, plan, Time(sec=100)), scenario)
    assert (back.plan_id, back.mode, back.algorithm, back.seed) == (plan.plan_id, plan.mode, plan.algorithm, plan.seed)
    assert back.abandoned == plan.abandoned and back.collected == plan.collected
    for u, b in zip(plan.uavs, back.uavs):
        assert b.uav_id == u.uav_id and b.alive == u.alive and b.stops == u.stops
        for field in ("start_x", "start_y", "dock_x", "dock_y", "speed_mps", "takeoff_s", "landing_s", "budget_s"):
            assert getattr(b, field) == pytest.approx(getattr(u, field), abs=1e-6), (u.uav_id, field)
    if any(u.stops for u in plan.uavs):
        assert back.start_time_s == pytest.approx(plan.start_time_s, abs=1e-6)
    assert check_plan(scenario, back) == []
    assert back.metrics["collected_priority"] == pytest.approx(plan.metrics["collected_priority"])


def test_a_message_naming_an_unknown_uav_is_refused_with_its_id() -> None:
    scenario = load_scenario(TINY)
    msg = itf.fleet_plan_msg(scenario, plan_mission(scenario, PlannerSettings(SearchSettings(**QUICK))), Time())
    msg.routes[0].uav_id = "uav_9"
    with pytest.raises(ValueError, match="unknown UAV id 'uav_9'"):
        plan_from_msg(msg, scenario)
