"""A campaign on a real DDS graph: sorties one after another, the planner restarted between them."""

from __future__ import annotations

from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import CampaignStatus, FleetPlan, MissionProgress, SensorState
from uav_fleet_planner.demo import mission_nodes
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.planner import PlannerNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "campaign_scenario.yaml")
#: At least three sorties of at most 600 s, 60 s apart, launch before the horizon.
CAMPAIGN = {"campaign": True, "campaign_horizon_s": 1500.0, "recharge_s": 60.0, "time_limit_s": 1.0}


class CampaignWatcher(Node):
    """Keeps every campaign report, plan, and the last progress of each sortie's plans."""

    def __init__(self, **kwargs) -> None:
        super().__init__("campaign_watcher", **kwargs)
        self.reports: list[CampaignStatus] = []
        self.plans: list[FleetPlan] = []
        self.finished: dict[int, MissionProgress] = {}  # plan id -> its finished progress
        self.create_subscription(CampaignStatus, itf.FLEET_CAMPAIGN, self.reports.append, itf.LATCHED)
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.plans.append, itf.LATCHED)
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.on_progress, itf.LATCHED)

    def on_progress(self, msg: MissionProgress) -> None:
        if msg.finished:
            self.finished.setdefault(msg.plan_id, msg)

    @property
    def over(self) -> bool:
        return bool(self.reports) and self.reports[-1].finished


def test_campaign_flies_three_sorties_and_loses_nothing(ros_graph) -> None:
    """Three or more sorties through planner, coordinator and sim proxies, the planner killed and started
    again after the first: each sortie ends with every sensor collected (none pending, assigned or
    abandoned), later sorties take off from the dock after the recharge, and no byte overflows."""
    nodes = mission_nodes(ros_graph.context, SCENARIO, 200.0, planner_params=CAMPAIGN)
    for n in nodes:
        ros_graph.add(n)
    watcher = ros_graph.add(CampaignWatcher(context=ros_graph.context))
    planner = next(n for n in nodes if isinstance(n, PlannerNode))
    assert ros_graph.spin_until(lambda: any(r.sortie == 1 and not r.flying for r in watcher.reports), timeout=60)
    ros_graph.remove(planner)
    ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in {**CAMPAIGN, "scenario_file": SCENARIO, "use_sim_time": True}.items()]))
    assert ros_graph.spin_until(lambda: watcher.over, timeout=90)

    launches = [p for p in watcher.plans if p.routes and any(r.waypoints for r in p.routes)]
    sorties = sorted({p.plan_id for p in launches})
    assert len(sorties) == watcher.reports[-1].sortie >= 3
    for p in launches:
        if p.plan_id != sorties[0]:
            assert all((r.start.x, r.start.y) == (500.0, 500.0) for r in p.routes), "not from the dock"
    for plan_id in sorties:
        progress = watcher.finished[plan_id]
        assert progress.pending == progress.assigned == progress.abandoned == 0
        assert all(r.state == SensorState.COLLECTED for r in progress.sensors)
    last = watcher.reports[-1]
    assert last.bytes_lost == 0 and last.overflow_events == 0
    assert last.bytes_collected > 8 * 100_000
