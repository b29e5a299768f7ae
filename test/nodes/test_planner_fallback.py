"""A planner killed and not restarted: the coordinator re-plans a failed UAV's sensors itself
with the planning core; a planner restarted afterwards adopts that plan and numbers on from it
(issue 8: the fault campaign's "kill -9 planner, then uav_3 fails" ended 19 sensors "mission
ended; planner silent, no re-plan")."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from rclpy.node import Node
from rclpy.parameter import Parameter

from diagnostic_msgs.msg import DiagnosticArray
from uav_fleet_msgs.msg import FleetPlan
from uav_fleet_planner.core.mission.ledger import SensorState as Ledger
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.planner import PlannerNode

from .test_mission import _no_sensor_lost
from .test_restarts import SIM, _collected_once, _graph

FAST = {"planner_timeout_s": 1.0, "status_timeout_s": 1.0}


def _kill_planner_then_uav(ros_graph, uav_id: str) -> tuple[dict, list[int], list[str]]:
    """Fly until a sensor is read, destroy the planner, then ``uav_id``'s proxy (as kill -9 does);
    returns the graph, the sensors ``uav_id`` still had and every /coordinator diagnostic message."""
    g = _graph(ros_graph, coordinator_params=FAST)
    coordinator = g["coordinator"]
    messages: list[str] = []
    probe = ros_graph.add(Node("fallback_probe", context=ros_graph.context))
    probe.create_subscription(DiagnosticArray, "/diagnostics", lambda m: messages.extend(
        s.message for s in m.status if s.name == "/coordinator"), 10)
    assert ros_graph.spin_until(lambda: coordinator.ledger.counts()["collected"] >= 1 and
                                coordinator.ledger.assigned_to(uav_id), timeout=60)
    ros_graph.remove(g["planner"])
    orphans = coordinator.ledger.assigned_to(uav_id)
    ros_graph.remove(g[uav_id])
    return g, orphans, messages


def test_with_the_planner_gone_the_coordinator_replans_a_failed_uavs_sensors(ros_graph) -> None:
    """The planner is destroyed, then uav_2: the coordinator drops uav_2 and, the planner being
    silent, makes plan 1 itself; uav_2's sensors end collected by a survivor or abandoned with the
    plan's reason, none "mission ended", none collected twice; /diagnostics says so."""
    g, orphans, messages = _kill_planner_then_uav(ros_graph, "uav_2")
    coordinator, recorder = g["coordinator"], g["recorder"]
    assert orphans
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    assert "uav_2" in coordinator.dropped
    assert coordinator.fallback_plan_id == 1 and recorder.plans[-1].plan_id == 1
    fallback = recorder.plans[-1]
    assert list(fallback.dead_uav_ids) == ["uav_2"]
    abandoned = dict(zip(fallback.abandoned_sensor_ids, fallback.abandoned_reasons))
    on_routes = {s for r in fallback.routes for w in r.waypoints for s in w.sensor_ids}
    by = _collected_once(recorder)
    for sid in orphans:
        record = coordinator.ledger.get(sid)
        assert "mission ended" not in record.reason, record
        if record.state == Ledger.COLLECTED:
            assert record.uav_id != "uav_2" and sid in on_routes and by[sid] == record.uav_id, record
        else:
            assert record.reason == abandoned[sid], record
    assert not any("mission ended" in r.reason for r in recorder.progress.sensors)
    assert ros_graph.spin_until(lambda: "planner silent: fallback plan 1 by the coordinator" in messages, timeout=5)


# timing-sensitive (a few seconds of silence decide it): run after the parallel suite, alone
@pytest.mark.serial
def test_a_planner_restarted_after_a_fallback_plan_numbers_on_from_it(ros_graph) -> None:
    """After the coordinator's fallback plan 1 a planner is started again with its state: it adopts
    plan 1; when uav_3 fails next, its re-plan is plan 2, taken by the coordinator and the
    proxies, and the mission finishes with no sensor given to two UAVs."""
    g, _, _ = _kill_planner_then_uav(ros_graph, "uav_2")
    coordinator, recorder = g["coordinator"], g["recorder"]
    assert ros_graph.spin_until(lambda: coordinator.fallback_plan_id == 1 == coordinator.ledger.plan_id, timeout=20)
    reborn = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=SIM + [
        Parameter("seed", value=0), Parameter("generations", value=5)]))
    assert ros_graph.spin_until(lambda: reborn.plans[-1].plan_id == 1, timeout=20), "plan 1 not adopted"
    adopted = reborn.plans[-1]
    assert not adopted.uav("uav_2").alive and adopted.uav("uav_1").sensor_ids == coordinator.route_sensors["uav_1"]
    assert ros_graph.spin_until(lambda: not coordinator._planner_silent(time.monotonic()), timeout=10)
    flying = [u for u in ("uav_1", "uav_3") if not recorder.finished and coordinator.ledger.assigned_to(u)]
    assert flying, "a survivor must still have sensors for the next re-plan to matter"
    ros_graph.remove(g[flying[-1]])
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 2, timeout=30), "plan 2 not taken"
    assert coordinator.fallback_plan_id == 1 and reborn.plans[-1].plan_id == 2
    survivor = g[next(u for u in ("uav_1", "uav_3") if u != flying[-1])]
    assert ros_graph.spin_until(lambda: survivor.session.route is not None and survivor.session.route.plan_id == 2, timeout=10)
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    _collected_once(recorder)
    assert [p.plan_id for p in reborn.plans] == [0, 1, 2]
    assert not any("mission ended" in r.reason for r in recorder.progress.sensors)


def test_the_planner_adopts_a_newer_plan_and_replans_over_a_rival_of_its_own_id(ros_graph) -> None:
    """A plan on fleet/plan newer than the planner's is adopted (the next re-plan numbers on from
    it); one of the planner's own id with other routes makes it re-plan at once, as id + 1."""
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=SIM[1:] + [
        Parameter("generations", value=5)]))
    probe = ros_graph.add(Node("rival_probe", context=ros_graph.context))
    pub = probe.create_publisher(FleetPlan, itf.FLEET_PLAN, itf.LATCHED)
    newer = itf.fleet_plan_msg(planner.scenario, planner.plans[-1], probe.get_clock().now().to_msg())
    newer.plan_id = 5
    pub.publish(newer)
    assert ros_graph.spin_until(lambda: planner.plans[-1].plan_id == 5, timeout=10)
    assert planner.store.plans()[-1][0] == 5 and planner.store.next_plan_id() == 6
    rival = itf.fleet_plan_msg(planner.scenario, planner.plans[-1], probe.get_clock().now().to_msg())
    rival.routes[0].uav_id, rival.routes[1].uav_id = rival.routes[1].uav_id, rival.routes[0].uav_id
    pub.publish(rival)
    assert ros_graph.spin_until(lambda: planner.plans[-1].plan_id == 6, timeout=10), "no re-plan over the rival"
    ros_graph.spin_for(0.5)
    assert planner.plans[-1].plan_id == 6, "its own plan 6 must not set off another re-plan"


#: a coordinator started in a fresh interpreter: which of sklearn and the kernel-loading thread it has
_STARTED = """
import sys, threading
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from uav_fleet_planner.nodes.coordinator import CoordinatorNode

context = Context()
rclpy.init(context=context)
node = CoordinatorNode(context=context, parameter_overrides=[Parameter("scenario_file", value=sys.argv[1])])
print(sorted({m.split(".")[0] for m in sys.modules} & {"sklearn"}),
      [t.name for t in threading.enumerate() if t.name == "search-warm-up"])
node.destroy_node()
context.try_shutdown()
"""


def test_a_coordinator_starts_without_sklearn_or_the_search_kernels() -> None:
    """A coordinator that is never asked to re-plan pays for neither: sklearn is imported where a
    tile is clustered, the search's kernels load at the first re-plan request (a fallback re-plan
    can only follow one)."""
    from .test_mission import SCENARIO

    done = subprocess.run([sys.executable, "-c", _STARTED, SCENARIO], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "[] []", done.stdout
