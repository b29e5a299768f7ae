"""Every tool that starts a node graph takes it from the fleet description: the fault campaign,
the SIGINT loop and the re-plan latency bench write no node command line of their own, so a
parameter added to the description reaches each of their graphs."""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import pytest

from uav_fleet_planner.core.default_scenario import load_default_scenario
from uav_fleet_planner.fleet import description
from uav_fleet_planner.fleet.runner import command

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml"
BUILDERS = ("uav_fleet_planner/faults/campaign.py", "scripts/sigint_loop.py", "scripts/replan_latency.py")
PROBE = "-p", "probe_parameter:=7"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _probed(cmd: list[str]) -> bool:
    return any(cmd[i:i + 2] == list(PROBE) for i in range(len(cmd) - 1))


@pytest.fixture
def probe(monkeypatch):
    """The description gives every node one more parameter, as a new one would."""
    nodes = description._fleet_nodes

    def with_probe(*args, **kwargs):
        return [replace(n, parameters={**n.parameters, "probe_parameter": 7})
                for n in nodes(*args, **kwargs)]

    monkeypatch.setattr(description, "_fleet_nodes", with_probe)


@pytest.mark.parametrize("path", BUILDERS)
def test_no_tool_writes_a_node_command_line_itself(path: str) -> None:
    text = (ROOT / path).read_text()
    assert "--ros-args" not in text and '"-p"' not in text and "__ns:=" not in text


def test_the_fault_campaign_runs_the_descriptions_fleet(probe, tmp_path: Path) -> None:
    """One row's graph: sim_clock, planner, a proxy per UAV of the built-in scenario, coordinator;
    the row's faults and node parameters given through the description."""
    from uav_fleet_planner.faults.campaign import Fault, Graph, fleet, row_parameters

    fault = Fault("uav_3 fails", lambda g, o: "", faults={"uav_3": {"fail_at_s": 1500.0}})
    entries = fleet("m1", str(tmp_path), 300.0, str(tmp_path / "k"), fault.faults, row_parameters(fault, 300.0))
    graph = Graph("m1", entries, tmp_path, {}, tmp_path)
    uavs = [u.id for u in load_default_scenario().uavs]
    assert graph.kinds == ["sim_clock", "planner", *uavs, "coordinator"]
    assert [graph.command(k) for k in graph.kinds] == [command(e, tmp_path) for e in entries]
    assert all(_probed(graph.command(k)) for k in graph.kinds)
    by_kind = dict(zip(graph.kinds, entries))
    assert by_kind["uav_3"].parameters["fail_at_s"] == 1500.0 and "fail_at_s" not in by_kind["uav_2"].parameters
    assert by_kind["coordinator"].parameters["status_timeout_s"] == 1.5
    assert by_kind["planner"].parameters["generations"] == 20
    assert all(e.parameters["state_dir"] == str(tmp_path) and e.parameters["mission_id"] == "m1" for e in entries)
    assert all(e.parameters.get("key_file") == str(tmp_path / "k") for e in entries if e.executable != "sim_clock")


def test_the_sigint_loop_runs_the_descriptions_fleet(probe, tmp_path: Path) -> None:
    commands = _script("sigint_loop").fleet_commands(SCENARIO, str(tmp_path))
    assert [kind for kind, _ in commands] == ["sim_clock", "planner", "uav_proxy", "uav_proxy", "uav_proxy",
                                              "coordinator"]
    assert all(_probed(cmd) for _, cmd in commands)


def test_the_replan_latency_bench_runs_the_descriptions_planner_and_coordinator_on_wall_time(
        probe, tmp_path: Path) -> None:
    commands = _script("replan_latency").fleet_commands(SCENARIO, str(tmp_path), 3, 20, 0.5)
    assert list(commands) == ["planner", "coordinator"]
    assert all(_probed(cmd) and "use_sim_time:=false" in cmd for cmd in commands.values())
    assert "replan_time_limit_s:=0.5" in commands["planner"] and "seed:=3" in commands["planner"]
    assert "planner_timeout_s:=60.0" in commands["coordinator"]  # its fallback does not stand in for the planner
    capped = _script("replan_latency").fleet_commands(SCENARIO, str(tmp_path), 3, 20, 0.5, first_limit=5.0)
    assert "time_limit_s:=5.0" in capped["planner"] and "time_limit_s:=0.0" in commands["planner"]


def test_a_part_of_the_fleet_names_known_executables() -> None:
    with pytest.raises(description.FleetError, match="executables: 'planer' is not one of"):
        description.FleetArgs(executables=("planer",))
    with pytest.raises(description.FleetError, match="node_parameters: 'proxy' is not one of"):
        description.FleetArgs(node_parameters={"proxy": {"x": 1}})
