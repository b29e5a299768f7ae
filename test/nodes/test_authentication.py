"""Authenticated mission traffic on a real graph: forged, replayed and unsigned messages change nothing.

Every node here has the same fleet key file; the probe plays the attacker (no key, or a key of
its own under the fleet's key id) or replays what it heard from a genuine sender.
"""

from __future__ import annotations

import secrets
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from uav_fleet_msgs.msg import SensorNetworkUpdate, SensorNode, UavStatus
from uav_fleet_msgs.srv import Replan
from uav_fleet_planner.core.auth import FleetKey, KeyRing, Signer, generate_key_file
from uav_fleet_planner.demo import MissionRecorder, mission_nodes
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.auth import PARAMETERS, MessageAuth, signed
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.diagnostics import DIAGNOSTICS
from uav_fleet_planner.nodes.parameters import declare
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


@pytest.fixture
def key_file(tmp_path) -> str:
    path = tmp_path / "fleet.key"
    generate_key_file(path, "test")
    return str(path)


@pytest.fixture
def fleet(ros_graph, key_file):
    """Planner and coordinator with the fleet key, plan 0 applied."""
    common = [Parameter("scenario_file", value=SCENARIO), Parameter("key_file", value=key_file)]
    planner = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        *common, Parameter("generations", value=5), Parameter("replan_time_limit_s", value=0.3)]))
    coordinator = ros_graph.add(CoordinatorNode(context=ros_graph.context, parameter_overrides=[
        *common, Parameter("status_timeout_s", value=60.0), Parameter("startup_timeout_s", value=60.0)]))
    assert ros_graph.spin_until(lambda: coordinator.ledger.plan_id == 0, timeout=10)
    return planner, coordinator


def probe(ros_graph, key_file: str = "") -> Node:
    node = ros_graph.add(Node(f"probe_{secrets.token_hex(3)}", context=ros_graph.context,
                              parameter_overrides=[Parameter("key_file", value=key_file)]))
    declare(node, PARAMETERS)
    node.auth = MessageAuth(node)
    return node


def forged(msg, key_id: str = "test"):
    """``msg`` signed under the fleet's key id with a key the fleet does not hold."""
    return signed(msg, Signer(KeyRing((FleetKey(key_id, secrets.token_bytes(32)),)), "/uav_2/uav_proxy"))


def test_a_forged_failed_status_on_the_uavs_own_topic_changes_nothing(ros_graph, fleet) -> None:
    planner, coordinator = fleet
    attacker = probe(ros_graph)
    seen: list[DiagnosticStatus] = []
    attacker.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: seen.extend(m.status), 10)
    pub = attacker.create_publisher(UavStatus, itf.uav_topic("uav_2", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=20)
    failed = UavStatus(uav_id="uav_2", state=UavStatus.FAILED, battery_s=100.0, detail="forged")
    pub.publish(failed)  # unsigned
    pub.publish(forged(UavStatus(uav_id="uav_2", state=UavStatus.FAILED, battery_s=100.0)))  # another key
    for node in (planner, coordinator):
        assert ros_graph.spin_until(lambda n=node: n.auth.verifier.refused == {"missing": 1, "wrong": 1})
    ros_graph.spin_until(lambda: coordinator.dropped, timeout=1.0)  # a drop would follow at once
    assert "uav_2" not in coordinator.dropped and "uav_2" not in coordinator.latest
    assert "uav_2" not in planner.latest_status and len(planner.plans) == 1
    assert ros_graph.spin_until(lambda: any(
        s.name == "/coordinator: authentication" and s.level == DiagnosticStatus.WARN
        and "2 refused (missing 1, wrong 1)" in s.message for s in seen))


def test_a_replayed_genuine_status_is_refused(ros_graph, fleet, key_file) -> None:
    """A sim proxy with the fleet key: its statuses are taken; one of them published again is not."""
    planner, coordinator = fleet
    ros_graph.add(UavProxyNode(context=ros_graph.context, namespace="uav_1", parameter_overrides=[
        Parameter("uav_id", value="uav_1"), Parameter("scenario_file", value=SCENARIO),
        Parameter("key_file", value=key_file)]))
    eavesdropper = probe(ros_graph)
    heard: list[UavStatus] = []
    eavesdropper.create_subscription(UavStatus, itf.uav_topic("uav_1", "status"), heard.append, itf.STREAM)
    assert ros_graph.spin_until(lambda: len(heard) >= 3 and coordinator.auth.verifier.accepted >= 3, timeout=20)
    assert coordinator.auth.verifier.refused == {} and "uav_1" in coordinator.latest
    pub = eavesdropper.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
    assert ros_graph.spin_until(lambda: pub.get_subscription_count() >= 3, timeout=20)
    pub.publish(heard[0])
    for node in (planner, coordinator):
        assert ros_graph.spin_until(lambda n=node: n.auth.verifier.refused == {"replayed": 1})


def test_a_forged_replan_request_is_refused(ros_graph, fleet, key_file) -> None:
    planner, _ = fleet
    attacker = probe(ros_graph)
    client = attacker.create_client(Replan, itf.REPLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=5)

    def call(request: Replan.Request) -> Replan.Response:
        future = client.call_async(request)
        assert ros_graph.spin_until(future.done, timeout=15)
        return future.result()

    response = call(Replan.Request(dropped_uav_ids=["uav_2"], reason="forged"))
    assert not response.success and response.message.startswith("refused: authentication missing")
    response = call(forged(Replan.Request(dropped_uav_ids=["uav_2"], reason="forged")))
    assert not response.success and response.message.startswith("refused: authentication wrong")
    assert len(planner.plans) == 1 and planner.plans[-1].uav("uav_2").alive
    operator = probe(ros_graph, key_file)  # the same request from a holder of the key is served
    client = operator.create_client(Replan, itf.REPLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=5)
    response = call(operator.auth.sign(Replan.Request(dropped_uav_ids=["uav_2"], reason="operator")))
    assert response.success and not planner.plans[-1].uav("uav_2").alive


def test_an_unsigned_sensor_update_is_refused_a_signed_one_planned(ros_graph, fleet, key_file) -> None:
    planner, _ = fleet
    attacker, operator = probe(ros_graph), probe(ros_graph, key_file)
    pubs = [n.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, itf.SENSOR_UPDATES)
            for n in (attacker, operator)]
    assert ros_graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs), timeout=20)
    died = SensorNetworkUpdate(event=SensorNetworkUpdate.DIED, sensor=SensorNode(id=1))
    pubs[0].publish(died)
    assert ros_graph.spin_until(lambda: planner.auth.verifier.refused == {"missing": 1})
    pubs[1].publish(operator.auth.sign(died))
    assert ros_graph.spin_until(lambda: len(planner.plans) == 2, timeout=10) and 1 in planner.died


def test_the_fleet_with_a_key_flies_the_mission_as_before(ros_graph) -> None:
    """The fleet description generates a key for the run: every status and upload is signed and
    taken, nothing refused, every sensor collected once or abandoned with a reason."""
    nodes = [ros_graph.add(n) for n in mission_nodes(ros_graph.context, SCENARIO, 100.0,
                                                     planner_params={"generations": 20})]
    recorder = next(n for n in nodes if isinstance(n, MissionRecorder))
    assert ros_graph.spin_until(lambda: recorder.finished, timeout=120)
    checked = [n for n in nodes if isinstance(n, (PlannerNode, CoordinatorNode))]
    assert all(n.auth.enabled and n.auth.verifier.accepted > 0 and not n.auth.verifier.refused for n in checked)
    p = recorder.progress
    assert p.pending == 0 and p.assigned == 0 and p.collected == p.total and not p.dropped_uavs


def test_the_tag_survives_the_wire_float32_rounding_and_cdr_padding_included(key_file) -> None:
    """What the receiver gets (float32 fields rounded, CDR padding whatever it was) verifies."""
    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message

    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = Node("wire", context=context, parameter_overrides=[Parameter("key_file", value=key_file)])
        declare(node, PARAMETERS)
        sender, receiver = MessageAuth(node), MessageAuth(node)
        for i in range(200):
            msg = UavStatus(uav_id="uav_1", state=i % 8, battery_s=1199.9 - i / 7,
                            battery_pct=99.99459282557169 - i / 3, sensors_collected=list(range(i % 5)), missed_reasons=["é" * (i % 3)],
                            sensors_missed=[7] if i % 3 else [])
            got = deserialize_message(serialize_message(sender.sign(msg)), UavStatus)
            assert receiver.refused("uav_1/status", got) is None, i
        got.battery_s += 1.0
        got.auth.counter += 1
        assert receiver.refused("uav_1/status", got).startswith("wrong")
        node.destroy_node()
    finally:
        context.try_shutdown()


@pytest.mark.parametrize("name", ["coordinator", "uav_proxy", "planner"])
def test_a_key_file_that_cannot_be_used_is_one_fatal_line_and_exit_code_2(capfd, tmp_path, name) -> None:
    import importlib

    bad = tmp_path / "fleet.key"
    bad.write_text(f"k1 {'ab' * 31}\n")  # 62 hex digits
    module = importlib.import_module(f"uav_fleet_planner.nodes.{name}")
    extra = ["-p", "uav_id:=uav_1"] if name == "uav_proxy" else []
    code = module.main(["node", "--ros-args", "-p", f"scenario_file:={SCENARIO}", "-p", f"key_file:={bad}", *extra])
    err = capfd.readouterr().err
    fatal = [line for line in err.splitlines() if "FATAL" in line]
    assert code == 2 and len(fatal) == 1 and "Traceback" not in err, err
    assert f"key file {bad}, line 1: expected '<key id> <64 hex digits>'" in fatal[0] and "abab" not in err
