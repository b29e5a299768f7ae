"""The planner's first plan ends on generations; a wall-clock cap that cuts it short says so."""

from __future__ import annotations

from pathlib import Path

from rclpy.parameter import Parameter

from uav_fleet_planner.nodes.planner import PlannerNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


def _planner(ros_graph, **params) -> PlannerNode:
    return ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), *(Parameter(k, value=v) for k, v in params.items())]))


def test_default_first_plan_runs_every_generation_without_a_warning(ros_graph, capfd) -> None:
    planner = _planner(ros_graph, generations=5)
    assert planner.get_parameter("time_limit_s").value == 0.0
    assert planner.plans[0].generations_run == 5
    assert "ended the first plan" not in capfd.readouterr().err


def test_a_cap_that_fires_logs_the_generations_run(ros_graph, capfd) -> None:
    planner = _planner(ros_graph, generations=1_000_000, time_limit_s=0.2)
    run = planner.plans[0].generations_run
    assert run < 1_000_000
    err = capfd.readouterr().err
    assert f"time_limit_s (0.2 s) ended the first plan after {run} of 1000000 generations" in err, err
