"""A campaign on a real DDS graph: sorties one after another, the planner restarted between them."""

from __future__ import annotations

from pathlib import Path

import pytest

from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import SensorState
from uav_fleet_planner.campaign_demo import CampaignRecorder
from uav_fleet_planner.demo import mission_nodes
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "campaign_scenario.yaml")
#: At least three sorties of at most 600 s, 60 s apart, launch before the horizon.
CAMPAIGN = {"campaign": True, "campaign_horizon_s": 1500.0, "recharge_s": 60.0, "time_limit_s": 1.0}


def test_campaign_flies_three_sorties_and_loses_nothing(ros_graph) -> None:
    """Three or more sorties through planner, coordinator and sim proxies, the planner killed and
    started again after the first: each sortie ends with no sensor pending or assigned and every
    one collected or left with a reason (and the coordinator keeps that ledger), later sorties
    take off from the dock after the recharge, the data is read, and no byte overflows."""
    # 100x: the planner's wall-clock time limit costs 100 simulated s a plan, so that three
    # sorties fit before the horizon even on a loaded machine
    nodes = mission_nodes(ros_graph.context, SCENARIO, 100.0, planner_params=CAMPAIGN)
    for n in nodes:
        ros_graph.add(n)
    recorder = ros_graph.add(CampaignRecorder(context=ros_graph.context))
    planner = next(n for n in nodes if isinstance(n, PlannerNode))
    assert ros_graph.spin_until(lambda: any(r.sortie == 1 and not r.flying for r in recorder.reports), timeout=60)
    ros_graph.remove(planner)
    ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in {**CAMPAIGN, "scenario_file": SCENARIO, "use_sim_time": True}.items()]))
    assert ros_graph.spin_until(lambda: recorder.over, timeout=90)

    sorties = recorder.sortie_progress()
    assert len(sorties) == recorder.reports[-1].sortie >= 3
    assert [r.sortie for r, _ in sorties] == list(range(len(sorties)))
    plans = {p.plan_id: p for p in recorder.plans}
    for (launch, progress), (after, _) in zip(sorties, sorties[1:] + [(None, None)]):
        assert progress is not None and progress.pending == progress.assigned == 0
        assert all(r.state == SensorState.COLLECTED or r.reason for r in progress.sensors)
        assert progress.collected > 0
        if launch.sortie > 0:
            assert all((r.start.x, r.start.y) == (500.0, 500.0) for r in plans[launch.plan_id].routes)
        if after is not None:
            assert after.launch_s >= launch.launch_s + 60.0, "the next sortie did not wait for the recharge"
    coordinator = next(n for n in nodes if isinstance(n, CoordinatorNode))
    for launch, progress in sorties[:-1]:  # the coordinator keeps every finished sortie's ledger
        kept = coordinator.store.get(f"sortie_ledger_{launch.plan_id}")
        assert [(sid, state) for sid, state, _, _ in kept] == [(r.sensor_id, r.state) for r in progress.sensors]
    last = recorder.reports[-1]
    assert last.bytes_lost == 0 and last.overflow_events == 0 and last.age_violations == 0
    assert last.bytes_collected > 8 * 100_000
    # the sensor model took each read from the ledger: its own time and the bytes the UAV reported
    reads = [r for _, progress in sorties for r in progress.sensors if r.state == SensorState.COLLECTED]
    assert all(r.read_s >= 0 and r.data_bytes > 0 for r in reads)
    assert last.bytes_collected == pytest.approx(sum(r.data_bytes for r in reads))
