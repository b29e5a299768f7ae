"""Relative names: two whole fleets in /fleetA and /fleetB on one domain, without crosstalk.

Fleet A's proxies run in their own namespaces (/fleetA/uav_N), fleet B's in the fleet's
(/fleetB, with uav_id set); both meet their planner and coordinator at <fleet>/uav_N/....
One sim_clock publishes the absolute /clock for both. uav_2 fails in fleet A only.
"""

from __future__ import annotations

from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import FleetPlan, MissionProgress
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.sim_clock import SimClockNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


class FleetProbe(Node):
    """Every plan and the latest progress of the fleet in the probe's namespace."""

    def __init__(self, namespace: str, context) -> None:
        super().__init__("probe", namespace=namespace, context=context)
        self.plans: list[FleetPlan] = []
        self.progress: MissionProgress | None = None
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.plans.append, itf.LATCHED)
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self._on_progress, itf.LATCHED)

    def _on_progress(self, msg: MissionProgress) -> None:
        self.progress = msg

    @property
    def finished(self) -> bool:
        return self.progress is not None and self.progress.finished


def _fleet(ros_graph, namespace: str, own_proxy_namespaces: bool, faults: dict[str, float]) -> FleetProbe:
    ctx = ros_graph.context
    sim = [Parameter("use_sim_time", value=True), Parameter("scenario_file", value=SCENARIO)]
    ros_graph.add(PlannerNode(context=ctx, namespace=namespace, parameter_overrides=[
        *sim, Parameter("generations", value=5), Parameter("replan_time_limit_s", value=0.3)]))
    ros_graph.add(CoordinatorNode(context=ctx, namespace=namespace, parameter_overrides=sim))
    for uav in load_scenario(SCENARIO).uavs:
        params = [*sim, Parameter("status_rate_hz", value=20.0)]
        params += [Parameter(k, value=v) for k, v in faults.items() if uav.id == "uav_2"]
        if own_proxy_namespaces:  # uav_id from the namespace
            ros_graph.add(UavProxyNode(context=ctx, namespace=f"{namespace}/{uav.id}", parameter_overrides=params))
        else:
            ros_graph.add(UavProxyNode(context=ctx, namespace=namespace,
                                       parameter_overrides=[*params, Parameter("uav_id", value=uav.id)]))
    return ros_graph.add(FleetProbe(namespace, ctx))


def test_two_fleets_share_a_domain_without_crosstalk(ros_graph) -> None:
    ros_graph.add(SimClockNode(context=ros_graph.context, parameter_overrides=[Parameter("time_scale", value=100.0)]))
    a = _fleet(ros_graph, "/fleetA", own_proxy_namespaces=True, faults={"fail_at_s": 120.0})
    b = _fleet(ros_graph, "/fleetB", own_proxy_namespaces=False, faults={})
    topics = {name for name, _ in a.get_topic_names_and_types()}
    for fleet in ("/fleetA", "/fleetB"):
        assert {f"{fleet}/fleet/plan", f"{fleet}/fleet/progress", f"{fleet}/uav_1/route",
                f"{fleet}/uav_2/status"} <= topics, sorted(topics)
    assert not {"/fleet/plan", "/uav_1/route", "/uav_1/status"} & topics
    assert ros_graph.spin_until(lambda: a.finished and b.finished, timeout=150), (a.progress, b.progress)
    assert list(a.progress.dropped_uavs) == ["uav_2"] and len(a.plans) >= 2
    assert not b.progress.dropped_uavs and [p.plan_id for p in b.plans] == [0]
    for probe in (a, b):
        assert probe.progress.pending == 0 and probe.progress.assigned == 0 and probe.progress.collected > 0
