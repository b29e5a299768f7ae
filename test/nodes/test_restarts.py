"""Restarts and faults on a real DDS graph: each node kind, the whole graph, a frozen proxy, a
stopped clock, a silent planner, a UAV that never reports (issue 8, smallest size that shows it).

"Killing" a node here is destroying it without a word, as kill -9 would: everything it keeps
is committed before it publishes, so what a -9 loses is exactly what this loses. The fault
campaign (``make faults``) does the same with real processes and real signals.
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.parameter import Parameter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from uav_fleet_msgs.msg import FleetPlan, MissionProgress, Route, RouteWaypoint, SensorState, UavStatus
from uav_fleet_msgs.srv import Replan
from uav_fleet_planner.core.mission.ledger import SensorState as Ledger
from uav_fleet_planner.demo import MissionRecorder, mission_nodes
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.sim_clock import SimClockNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

from .test_mission import SCENARIO, TIME_SCALE, _no_sensor_lost

SIM = [Parameter("use_sim_time", value=True), Parameter("scenario_file", value=SCENARIO)]


def _graph(ros_graph, time_scale: float = TIME_SCALE, **kwargs) -> dict:
    nodes = mission_nodes(ros_graph.context, SCENARIO, time_scale, planner_params={"generations": 5},
                          key_file="none", **kwargs)  # nodes are restarted by hand, without a key
    for n in nodes:
        ros_graph.add(n)
    kinds = {"clock": SimClockNode, "planner": PlannerNode, "coordinator": CoordinatorNode, "recorder": MissionRecorder}
    named = {name: next(n for n in nodes if isinstance(n, kind)) for name, kind in kinds.items()}
    named.update({n.uav_id: n for n in nodes if isinstance(n, UavProxyNode)})
    return named


def _collected_once(recorder: MissionRecorder) -> dict[int, str]:
    """Who collected each sensor, asserting that no sensor was collected by two UAVs."""
    by: dict[int, str] = {}
    for uav_id, status in recorder.latest.items():
        for sid in status.sensors_collected:
            assert by.setdefault(sid, uav_id) == uav_id, f"sensor {sid} collected by {by[sid]} and {uav_id}"
    return by


def _proxy(ros_graph, uav_id: str) -> UavProxyNode:
    return ros_graph.add(UavProxyNode(context=ros_graph.context, namespace=uav_id, parameter_overrides=SIM + [
        Parameter("uav_id", value=uav_id), Parameter("status_rate_hz", value=20.0)]))


def test_whole_graph_restarted_mid_mission_carries_on_and_loses_nothing(ros_graph) -> None:
    """Every node killed at once and started again: same plan, time, places, ledger; then it finishes."""
    g = _graph(ros_graph)
    coordinator = g["coordinator"]
    assert ros_graph.spin_until(lambda: coordinator.ledger.counts()["collected"] >= 6, timeout=60)
    collected = {r.sensor_id: r.uav_id for r in coordinator.ledger.as_rows() if r.state == Ledger.COLLECTED}
    sim_s, plan_ids = g["clock"].sim_s, [p.plan_id for p in g["planner"].plans]
    places = {u: (g[u].backend.snapshot()["x"], g[u].backend.snapshot()["y"]) for u in ("uav_1", "uav_2", "uav_3")}
    for node in list(ros_graph.nodes):
        ros_graph.remove(node)

    g = _graph(ros_graph)
    assert g["clock"].sim_s >= sim_s, "time ran backwards"
    assert [p.plan_id for p in g["planner"].plans] == plan_ids, "the planner planned again"
    for u, xy in places.items():
        snap = g[u].backend.snapshot()
        assert (snap["x"], snap["y"]) == xy and snap["phase"] != "IDLE", u
    reborn = g["coordinator"]
    assert all(reborn.ledger.get(s).state == Ledger.COLLECTED and reborn.ledger.get(s).uav_id == u
               for s, u in collected.items())
    recorder = g["recorder"]
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    assert not recorder.progress.dropped_uavs
    by = _collected_once(recorder)
    assert set(collected) <= set(by) and recorder.progress.collected == len(by)
    uploads = {u.sensor_id: u for u in reborn.store.uploads()}
    assert set(uploads) == set(by) and all(uploads[s].uav_id == by[s] and uploads[s].data_bytes > 0 for s in by)


def test_restarted_coordinator_keeps_what_a_dead_uav_read_and_drops_it(ros_graph) -> None:
    """Issue 8: kill uav_2's proxy, then the coordinator; the new one keeps uav_2's uploads and
    drops uav_2, which never reports to it, after the start-up timeout; the mission finishes."""
    g = _graph(ros_graph, coordinator_params={"startup_timeout_s": 2.0})
    coordinator = g["coordinator"]
    assert ros_graph.spin_until(lambda: len(coordinator.ledger.ids(Ledger.COLLECTED)) >= 1 and any(
        r.uav_id == "uav_2" and r.state == Ledger.COLLECTED for r in coordinator.ledger.as_rows()), timeout=60)
    ros_graph.remove(g["uav_2"])
    ros_graph.spin_for(1.0)
    read_by_2 = [r.sensor_id for r in coordinator.ledger.as_rows() if r.state == Ledger.COLLECTED and r.uav_id == "uav_2"]
    ros_graph.remove(coordinator)
    reborn = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=SIM + [
        Parameter("startup_timeout_s", value=2.0)]))
    assert all(reborn.ledger.get(s).state == Ledger.COLLECTED for s in read_by_2)
    recorder = g["recorder"]
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    assert list(recorder.progress.dropped_uavs) == ["uav_2"]
    assert reborn.dropped["uav_2"].startswith("never reported")
    assert reborn.store.dropped()["uav_2"].reason == reborn.dropped["uav_2"]
    _no_sensor_lost(recorder.progress)
    rows = {r.sensor_id: r for r in recorder.progress.sensors}
    assert all(rows[s].state == SensorState.COLLECTED and rows[s].uav_id == "uav_2" for s in read_by_2)
    assert not any("mission ended" in r.reason for r in recorder.progress.sensors if r.state == SensorState.ABANDONED)


def test_restarted_planner_numbers_its_plans_after_the_last_one(ros_graph) -> None:
    """Issue 8: plan 1, planner restarted, next re-plan is plan 2 (not a second, stale plan 1)."""
    params = [Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=params))
    probe = ros_graph.add(Node("replan_probe", context=ros_graph.context))
    client = probe.create_client(Replan, itf.REPLAN_SERVICE)

    def replan(dropped: list[str]) -> int:
        assert client.wait_for_service(timeout_sec=5)
        future = client.call_async(Replan.Request(dropped_uav_ids=dropped, reason="test"))
        assert ros_graph.spin_until(future.done, timeout=10) and future.result().success, future.result()
        return future.result().plan.plan_id

    assert replan(["uav_2"]) == 1
    ros_graph.remove(planner)
    reborn = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=params))
    assert [p.plan_id for p in reborn.plans] == [0, 1] and not reborn.plans[-1].uav("uav_2").alive
    got: list[FleetPlan] = []
    probe.create_subscription(FleetPlan, itf.FLEET_PLAN, got.append, itf.LATCHED)
    assert ros_graph.spin_until(lambda: got, timeout=10) and got[-1].plan_id == 1, "republishes its latest plan"
    assert replan(["uav_2", "uav_3"]) == 2


def test_restarted_sim_clock_never_runs_backwards(ros_graph) -> None:
    clock = ros_graph.add(SimClockNode(context=ros_graph.context,
                                       parameter_overrides=[Parameter("time_scale", value=100.0)]))
    ros_graph.spin_for(0.5)
    last = clock.sim_s
    assert last > 10.0
    ros_graph.remove(clock)
    reborn = ros_graph.add(SimClockNode(context=ros_graph.context,
                                        parameter_overrides=[Parameter("time_scale", value=100.0)]))
    assert reborn.sim_s >= last


def test_a_frozen_proxy_that_comes_back_collects_nothing_given_to_another(ros_graph) -> None:
    """Issue 8: a proxy frozen (not spun, as under SIGSTOP) is dropped and its sensors re-planned;
    when it resumes it holds, takes its empty route and flies to the dock: no double collection."""
    g = _graph(ros_graph, time_scale=50.0, coordinator_params={"status_timeout_s": 1.0})
    coordinator, frozen = g["coordinator"], g["uav_2"]
    route_2 = set(g["planner"].plans[0].uav("uav_2").sensor_ids)
    assert ros_graph.spin_until(lambda: frozen.backend.snapshot()["phase"] in ("TRANSIT", "HOVER") and
                                len(frozen.backend.snapshot()["collected"]) >= 1, timeout=60)
    ros_graph.executor.remove_node(frozen)
    before = set(frozen.backend.snapshot()["collected"])
    assert route_2 - before, "uav_2 must still have sensors to read"
    assert ros_graph.spin_until(lambda: "uav_2" in coordinator.dropped and coordinator.ledger.plan_id >= 1, timeout=20)
    ros_graph.spin_for(1.0)  # the others fly on while uav_2 is frozen
    assert not coordinator.finished
    ros_graph.executor.add_node(frozen)
    recorder = g["recorder"]
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    by = _collected_once(recorder)
    assert {s for s, u in by.items() if u == "uav_2"} == before, "uav_2 read sensors after it was dropped"
    assert recorder.latest["uav_2"].state == UavStatus.LANDED, "sent to the dock"


def test_a_uav_that_never_reports_is_dropped_after_the_startup_timeout(ros_graph) -> None:
    g = _graph(ros_graph, coordinator_params={"startup_timeout_s": 2.0})
    ros_graph.remove(g["uav_3"])  # its proxy never comes up
    recorder, coordinator = g["recorder"], g["coordinator"]
    assert ros_graph.spin_until(lambda: "uav_3" in coordinator.dropped, timeout=15)
    assert coordinator.dropped["uav_3"].startswith("never reported in")
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=90)
    _no_sensor_lost(recorder.progress)
    assert list(recorder.progress.dropped_uavs) == ["uav_3"] and recorder.plans[-1].plan_id >= 1
    assert not any("mission ended" in r.reason for r in recorder.progress.sensors)


def test_every_node_reports_diagnostics_and_the_coordinator_sees_clock_and_planner_stop(ros_graph) -> None:
    """/diagnostics: one status per node and per UAV link; a stopped /clock and a silent planner are reported."""
    clock = ros_graph.add(SimClockNode(context=ros_graph.context, parameter_overrides=[
        Parameter("time_scale", value=10.0)]))
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=SIM + [
        Parameter("generations", value=5)]))
    ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=SIM + [
        Parameter("clock_timeout_s", value=1.0), Parameter("planner_timeout_s", value=2.0)]))
    _proxy(ros_graph, "uav_1")
    probe = ros_graph.add(Node("diag_probe", context=ros_graph.context))
    latest: dict[str, DiagnosticStatus] = {}
    probe.create_subscription(DiagnosticArray, "/diagnostics",
                              lambda m: latest.update({s.name: s for s in m.status}), 10)
    names = {"/sim_clock", "/planner", "/coordinator", "/uav_1/uav_proxy", "/uav_1/uav_proxy: uav_1 link",
             "/coordinator: uav_1 link", "/coordinator: uav_2 link"}
    assert ros_graph.spin_until(lambda: names <= set(latest) and latest["/coordinator"].level == DiagnosticStatus.OK,
                                timeout=15), {n: s.message for n, s in latest.items()}
    assert latest["/coordinator: uav_1 link"].level == DiagnosticStatus.OK
    assert latest["/coordinator: uav_2 link"].level == DiagnosticStatus.WARN  # no proxy: no status yet
    ros_graph.remove(clock)
    assert ros_graph.spin_until(lambda: "/clock stopped" in latest["/coordinator"].message, timeout=10)
    assert latest["/coordinator"].level == DiagnosticStatus.WARN
    ros_graph.remove(planner)
    assert ros_graph.spin_until(lambda: "planner silent" in latest["/coordinator"].message, timeout=10)


def _route(uav_id: str, plan_id: int, far_x: float) -> Route:
    """A one-waypoint route for ``uav_id`` out to x = ``far_x`` (the mission fixture's map)."""
    w = RouteWaypoint(cp_id=1, sensor_ids=[1], arrival_s=0.0, departure_s=10.0)
    w.position.x, w.position.y = far_x, 1000.0
    r = Route(uav_id=uav_id, plan_id=plan_id, waypoints=[w])
    r.dock.x, r.dock.y = 1000.0, 1000.0
    return r


def test_the_battery_check_never_uses_a_route_the_uav_has_not_received(ros_graph) -> None:
    """Issue 8: plan 1 gives uav_1 a route it cannot fly; statuses still of plan 0 (its route is
    not on board yet) change nothing; statuses of plan 1 have it re-planned, not dropped."""
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("startup_timeout_s", value=60.0)]))
    probe = ros_graph.add(Node("plan_probe", context=ros_graph.context))
    plans = probe.create_publisher(FleetPlan, itf.FLEET_PLAN, itf.LATCHED)
    status = probe.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    plans.publish(FleetPlan(plan_id=0, routes=[_route("uav_1", 0, 1100.0)]))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=10)
    plans.publish(FleetPlan(plan_id=1, routes=[_route("uav_1", 1, 1_000_000.0)]))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 1, timeout=10)
    assert ros_graph.spin_until(lambda: status.get_subscription_count() >= 1, timeout=20)

    def send(plan_id: int) -> None:
        msg = UavStatus(uav_id="uav_1", plan_id=plan_id, state=UavStatus.EN_ROUTE, battery_s=600.0,
                        current_waypoint=0)
        msg.pose.position.x, msg.pose.position.y = 1000.0, 1000.0
        status.publish(msg)

    for _ in range(10):
        send(0)
        ros_graph.spin_for(0.1)
    assert not coordinator.short_of_battery and "uav_1" not in coordinator.dropped
    for _ in range(5):
        send(1)
        ros_graph.spin_for(0.1)
    assert coordinator.short_of_battery == {"uav_1": 1}, "short of battery for plan 1's route: re-plan it"
    assert "uav_1" not in coordinator.dropped, "a UAV short of battery stays in the mission"


def test_a_replan_with_nobody_new_out_is_made_only_for_a_short_battery_or_a_sensor_read_by_another(ros_graph) -> None:
    """The coordinator's two reasons to re-plan with the same UAVs out are honoured; a call
    that changes nothing is answered with the current plan."""
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]))
    probe = ros_graph.add(Node("short_probe", context=ros_graph.context))
    client = probe.create_client(Replan, itf.REPLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=5)
    plan0 = planner.plans[0]
    first = plan0.uav("uav_1").stops[0]

    def status(uav_id: str, battery_s: float) -> UavStatus:
        s = UavStatus(uav_id=uav_id, plan_id=0, state=UavStatus.EN_ROUTE, battery_s=battery_s, current_waypoint=0)
        s.header.stamp = planner.get_clock().now().to_msg()
        s.pose.position.x, s.pose.position.y = first.x, first.y
        return s

    def call(**fields) -> int:
        future = client.call_async(Replan.Request(reason="test", **fields))
        assert ros_graph.spin_until(future.done, timeout=10) and future.result().success, future.result().message
        return future.result().plan.plan_id

    assert call(uav_states=[status("uav_1", 1100.0)]) == 0, "nothing changed: no new plan"
    assert call(uav_states=[status("uav_1", 50.0)]) == 1, "uav_1 cannot fly its route: re-planned"
    taken = planner.plans[1].uav("uav_2").sensor_ids[0]
    assert call(collected_sensor_ids=[taken]) == 2, "a sensor on uav_2's route read by another UAV"
    assert taken not in planner.plans[2].visited_sensors
    assert call() == 2


def test_real_kill_minus_nine_of_every_node_kind_then_restart_loses_nothing(ros_graph, tmp_path) -> None:
    """The installed executables fly a mission as separate processes; SIGKILL of sim_clock, planner,
    coordinator and uav_1's proxy mid-mission, each started again with the same parameters: the
    mission finishes with no UAV dropped, what was collected stays collected, nothing is pending or
    read twice, and SIGINT then ends every process with exit code 0 within 10 s."""
    import signal
    import subprocess
    import time

    from .test_mission import ROOT

    lib = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
    common = ["-p", "use_sim_time:=true", "-p", f"scenario_file:={SCENARIO}"]
    commands = {"sim_clock": [lib / "sim_clock", "--ros-args", "-p", "time_scale:=50.0"],
                "planner": [lib / "planner", "--ros-args", *common, "-p", "generations:=5"],
                "coordinator": [lib / "coordinator", "--ros-args", *common, "-p", "startup_timeout_s:=30.0"]}
    commands.update({u: [lib / "uav_proxy", "--ros-args", "-r", f"__ns:=/{u}", *common, "-p", f"uav_id:={u}"]
                     for u in ("uav_1", "uav_2", "uav_3")})
    recorder = ros_graph.add(MissionRecorder(["uav_1", "uav_2", "uav_3"], context=ros_graph.context))
    def start(kind: str) -> subprocess.Popen:
        with open(tmp_path / f"{kind}.log", "a") as log:
            return subprocess.Popen([str(c) for c in commands[kind]], stdout=log, stderr=subprocess.STDOUT)

    procs = {kind: start(kind) for kind in commands}
    try:
        assert ros_graph.spin_until(lambda: recorder.progress is not None and recorder.progress.collected >= 4,
                                    timeout=90)
        before = {r.sensor_id for r in recorder.progress.sensors if r.state == SensorState.COLLECTED}
        for kind in ("sim_clock", "planner", "coordinator", "uav_1"):
            procs[kind].send_signal(signal.SIGKILL)
            procs[kind].wait(10)
            procs[kind] = start(kind)
        assert ros_graph.spin_until(lambda: recorder.finished, timeout=120), [p.poll() for p in procs.values()]
        _no_sensor_lost(recorder.progress)
        by = _collected_once(recorder)
        assert before <= set(by) and recorder.progress.plan_id == recorder.plans[0].plan_id == 0
        assert not recorder.progress.dropped_uavs
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 10
        killed = []
        for kind, p in procs.items():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
                killed.append(kind)
    failed = {k: (p.returncode, (tmp_path / f"{k}.log").read_text()[-1500:]) for k, p in procs.items()
              if k in killed or p.returncode}
    assert not killed, f"still running 10 s after SIGINT: {failed}"
    assert not failed, failed
