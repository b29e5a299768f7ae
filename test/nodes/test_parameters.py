"""Node parameters the ROS way: ranges and choices, runtime sets applied or refused with a reason,
-p against params files as rcl parses them, integer-for-double, one-line exit-2 errors, --help."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from uav_fleet_planner.nodes import coordinator, planner, sim_clock, uav_proxy
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.sim_clock import SimClockNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")
FLEET_SIM = ROOT / "config" / "fleet_sim.yaml"


def _declared(node_class, ros_args: list[str], namespace: str | None = None) -> dict[str, object]:
    """The parameter values a node gets from ``--ros-args ros_args`` as rcl parses them."""
    context = Context()
    rclpy.init(args=["test", "--ros-args", *ros_args], context=context, domain_id=0)
    try:
        node = node_class(context=context, **({"namespace": namespace} if namespace else {}))
        try:
            return {name: p.value for name, p in node._parameters.items()}
        finally:
            node.destroy_node()
    finally:
        context.try_shutdown()


def test_a_p_override_after_the_params_file_beats_it() -> None:
    """fleet_sim.yaml puts /** last, so -p after it wins; NODE:NAME:= beats a node-specific key."""
    assert _declared(SimClockNode, ["--params-file", str(FLEET_SIM)])["time_scale"] == 120.0
    assert _declared(SimClockNode, ["--params-file", str(FLEET_SIM), "-p", "time_scale:=20.0"])["time_scale"] == 20.0
    assert _declared(SimClockNode, ["--params-file", str(FLEET_SIM), "-p", "sim_clock:rate_hz:=25.0"])["rate_hz"] == 25.0
    values = _declared(CoordinatorNode, ["--params-file", str(FLEET_SIM), "-p", "use_sim_time:=false",
                                         "-p", f"scenario_file:={SCENARIO}"])
    assert values["use_sim_time"] is False and values["scenario_file"] == SCENARIO


def test_fleet_file_keys_match_a_fleet_moved_into_a_namespace() -> None:
    """/**/uav_2/uav_proxy reaches a proxy in /fleetA/uav_2, and its uav_id comes with it."""
    values = _declared(UavProxyNode, ["--params-file", str(FLEET_SIM), "-p", f"scenario_file:={SCENARIO}"],
                       namespace="/fleetA/uav_2")
    assert values["uav_id"] == "uav_2" and values["fail_at_s"] == 1200.0 and values["use_sim_time"] is True


def test_an_integer_for_a_double_is_taken_when_exact() -> None:
    assert _declared(SimClockNode, ["-p", "time_scale:=20"])["time_scale"] == 20.0
    values = _declared(CoordinatorNode, ["-p", "status_timeout_s:=5", "-p", f"scenario_file:={SCENARIO}"])
    assert values["status_timeout_s"] == 5.0 and isinstance(values["status_timeout_s"], float)


@pytest.mark.parametrize("module, ros_args, names", [
    (planner, ["-p", "population:=abc"], "population"),
    (planner, ["-p", "time_limit_s:=4000.0"], "time_limit_s"),
    (planner, ["-p", "time_limit_s:=-1.0"], "time_limit_s"),
    (planner, ["-p", "replan_time_limit_s:=-1.0"], "replan_time_limit_s"),
    (planner, ["-p", "f_m:=.nan"], "f_m"),
    (planner, ["-p", "mode:=sideways"], "mode"),
    (planner, ["-p", f"scenario_file:={SCENARIO}", "-p", "seed:=-1"], "seed"),
    (sim_clock, ["-p", "rate_hz:=0.0"], "rate_hz"),
    (sim_clock, ["-p", "time_scale:=.inf"], "time_scale"),
    (coordinator, ["-p", "check_rate_hz:=0.0"], "check_rate_hz"),
    (uav_proxy, ["-p", "uav_id:=uav_1", "-p", "status_rate_hz:=0.0"], "status_rate_hz"),
])
def test_a_bad_parameter_is_one_line_naming_it_and_exit_code_2(capfd, module, ros_args, names) -> None:
    """The node's main refuses it before doing anything: FATAL line with the name, no traceback."""
    code = module.main(["node", "--ros-args", *ros_args])
    err = capfd.readouterr().err
    assert code == 2, err
    fatal = [line for line in err.splitlines() if "FATAL" in line]
    assert len(fatal) == 1 and names in fatal[0], err
    assert "Traceback" not in err


def test_runtime_sets_are_applied_or_refused_with_the_reason(ros_graph) -> None:
    """Through the node's real set_parameters service, as ``ros2 param set`` calls it."""
    node = ros_graph.add(PlannerNode(context=ros_graph.context, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=5)]))
    probe = ros_graph.add(Node("param_probe", context=ros_graph.context))
    client = AsyncParameterClient(probe, "planner")
    assert client.wait_for_services(timeout_sec=5)

    def set_one(name: str, value) -> tuple[bool, str]:
        future = client.set_parameters([Parameter(name, value=value)])
        assert ros_graph.spin_until(future.done, timeout=20)
        result = future.result().results[0]
        return result.successful, result.reason

    ok, reason = set_one("mode", "foo")
    assert not ok and reason == "mode: 'foo' is not one of collaborative, non_collaborative"
    ok, reason = set_one("population", -1)
    assert not ok and "population" in reason and "out of range" in reason
    ok, reason = set_one("scenario_file", "/nonexistent.yaml")
    assert not ok and "read-only" in reason
    ok, reason = set_one("f_c", float("nan"))
    assert not ok
    assert set_one("seed", 5)[0] and set_one("mode", "non_collaborative")[0]
    settings = node.settings(0.5).search  # what the next re-plan uses
    assert (settings.seed, settings.mode) == (5, "non_collaborative")


def test_sim_clock_time_scale_changes_live(ros_graph) -> None:
    clock = ros_graph.add(SimClockNode(context=ros_graph.context, parameter_overrides=[
        Parameter("time_scale", value=10.0)]))
    result = clock.set_parameters([Parameter("time_scale", value=600.0)])[0]
    assert result.successful
    before, wall = clock.sim_s, clock._wall  # the change ticked: the new scale counts from here
    assert ros_graph.spin_until(lambda: clock._wall > wall, timeout=10)  # the next tick
    assert clock.sim_s - before == pytest.approx(600.0 * (clock._wall - wall))
    assert not clock.set_parameters([Parameter("rate_hz", value=10.0)])[0].successful  # read-only


def test_help_prints_the_parameters_and_starts_nothing() -> None:
    proc = subprocess.run([str(LIB / "planner"), "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: planner")
    for name in ("scenario_file", "mode", "time_limit_s", "replan_time_limit_s", "f_m", "sensor_batch_s"):
        assert f"  {name} (" in proc.stdout
    state = proc.stdout.split("mission state (kept on disk, resumed on restart):\n")[1]
    assert [line.split(" (")[0].strip() for line in state.splitlines()] == ["mission_id", "state_dir", "new_mission"]
    assert "plan 0" not in proc.stdout + proc.stderr
