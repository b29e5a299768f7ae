"""The planner and the coordinator wait on no QoS event handler per UAV: the executor walks every
waitable on each wake-up, and at 50 UAVs rclpy's default handlers made that 7 ms a status."""

from __future__ import annotations

from rclpy.parameter import Parameter

from uav_fleet_planner.bench.scale import large_scenario
from uav_fleet_planner.core.scenario import save_scenario
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode

UAVS = 30


def test_waitables_do_not_grow_with_the_fleet(ros_graph, tmp_path) -> None:
    scenario = large_scenario(60, UAVS, seed=0)
    path = tmp_path / "fleet.yaml"
    save_scenario(scenario, path)
    common = [Parameter("scenario_file", value=str(path)), Parameter("state_dir", value=str(tmp_path))]
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        *common, Parameter("generations", value=1)]))
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=common))
    for node in (planner, coordinator):
        per_uav = len(list(node.subscriptions)) + len(list(node.publishers))
        assert per_uav > 2 * UAVS  # a status subscription, a route and a path publisher per UAV ...
        assert len(list(node.waitables)) < UAVS, node.get_name()  # ... and no event handler of theirs
