"""make demo's figures: routes of the first and final plan, convergence with the paper's DE when the memetic converges at once."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image

from uav_fleet_planner.core.mission.flight_log import FlightLog
from uav_fleet_planner.core.pipeline import PlannerSettings, plan_mission
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.demo import MissionResult, converged_at_once, write_figures

TINY = Path(__file__).parent / "core" / "fixtures" / "tiny.yaml"


def _history(costs: list[float]) -> list[dict]:
    return [{"generation": g, "total_cost": c} for g, c in enumerate(costs)]


def test_converged_at_once_means_the_improvement_is_made_in_the_first_generations() -> None:
    assert converged_at_once(_history([9.0, 1.0] + [1.0] * 98))
    assert converged_at_once(_history([9.0, 5.0, 1.0001] + [1.0] * 97))  # 99 % of it by generation 2
    assert not converged_at_once(_history([9.0 - 0.08 * g for g in range(100)]))
    assert converged_at_once(_history([3.0]))


def test_figures_show_both_plans_and_both_searches_when_the_memetic_converges_at_once(tmp_path: Path) -> None:
    scenario = load_scenario(TINY)
    plan = plan_mission(scenario, PlannerSettings(SearchSettings(generations=10)))
    assert converged_at_once(plan.history), "the tiny scenario is solved in the first generations"
    result = MissionResult(scenario, [plan], [], None, {}, FlightLog(), [], 0.0, True)
    paths = write_figures(result, tmp_path)
    assert [p.name for p in paths] == ["routes_planned.png", "routes_final_plan.png", "convergence.png"]
    one_row = 4.6 * 110
    height, width, _ = matplotlib.image.imread(paths[2]).shape
    assert height >= 2 * one_row - 2 and width > height, "a second row: the paper's DE"
