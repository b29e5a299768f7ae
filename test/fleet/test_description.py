"""The fleet description (ROS-free): which nodes, namespaces and parameters a fleet gets."""

from __future__ import annotations

from pathlib import Path

import pytest

from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.fleet.description import (ARGUMENTS, SUPERVISED, FleetArgs, FleetError, NodeEntry, fleet_nodes,
                                                  fleet_scenario, fleet_scenario_file, fresh_start, parse_faults)
from uav_fleet_planner.mission_store import MissionStore

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml")


def _nodes(args: FleetArgs, tmp_path: Path, base_namespace: str = ""):
    scenario = fleet_scenario(args)
    return fleet_nodes(args, scenario, fleet_scenario_file(args, scenario, tmp_path), base_namespace)


def test_sim_fleet_has_clock_planner_one_proxy_per_uav_coordinator_and_recorder(tmp_path: Path) -> None:
    """Every UAV of the scenario gets a sim proxy in its namespace; all but sim_clock run on sim time."""
    nodes = _nodes(FleetArgs(scenario_file=SCENARIO, time_scale=60.0, record=str(tmp_path / "bag"),
                             faults={"uav_2": {"fail_at_s": 300.0}}), tmp_path)
    assert [(n.executable, n.namespace) for n in nodes] == [
        ("recorder", ""), ("sim_clock", ""), ("planner", ""), ("uav_proxy", "uav_1"), ("uav_proxy", "uav_2"),
        ("uav_proxy", "uav_3"), ("coordinator", "")]
    assert nodes[1].parameters == {"time_scale": 60.0}
    assert all(n.parameters["use_sim_time"] is True and n.parameters["scenario_file"] == SCENARIO
               for n in nodes if n.executable != "sim_clock")
    proxies = {n.namespace: n.parameters for n in nodes if n.executable == "uav_proxy"}
    assert proxies["uav_2"]["fail_at_s"] == 300.0 and "fail_at_s" not in proxies["uav_1"]
    assert all(p["uav_id"] == ns and p["backend"] == "sim" for ns, p in proxies.items())
    assert nodes[0].parameters["bag_path"] == str(tmp_path / "bag")


def test_a_subset_of_uavs_flies_a_scenario_copy_holding_only_them(tmp_path: Path) -> None:
    """``count``/``uavs`` write a scenario with only those UAVs, which every node reads."""
    for args in (FleetArgs(scenario_file=SCENARIO, count=2), FleetArgs.from_strings({"scenario": SCENARIO,
                                                                                     "uavs": "uav_2, uav_1"})):
        nodes = _nodes(args, tmp_path)
        files = {n.parameters.get("scenario_file") for n in nodes if n.executable != "sim_clock"}
        assert len(files) == 1
        subset = load_scenario(files.pop())
        assert [u.id for u in subset.uavs] == ["uav_1", "uav_2"]
        assert subset.sensors == load_scenario(SCENARIO).sensors
        assert [n.namespace for n in nodes if n.executable == "uav_proxy"] == ["uav_1", "uav_2"]


def test_sitl_fleet_takes_each_proxys_mavlink_parameters_from_the_sitl_config(tmp_path: Path) -> None:
    """No sim_clock, wall clock, and connection/target ids from config/fleet_sitl.yaml."""
    args = FleetArgs(backend="mavlink", sitl_config=str(ROOT / "config" / "fleet_sitl.yaml"), count=2)
    nodes = _nodes(args, tmp_path)
    assert [n.executable for n in nodes] == ["planner", "uav_proxy", "uav_proxy", "coordinator"]
    proxies = [n.parameters for n in nodes if n.executable == "uav_proxy"]
    assert [(p["connection"], p["target_system"], p["backend"]) for p in proxies] == [
        ("tcp:127.0.0.1:5760", 1, "mavlink"), ("tcp:127.0.0.1:5770", 2, "mavlink")]
    assert not any(n.parameters["use_sim_time"] for n in nodes)


def test_sitl_fleet_flies_the_sitl_configs_scenario_with_its_planner_and_coordinator_sections(tmp_path: Path) -> None:
    """With no scenario given, every node reads the scenario named under ``/**`` of fleet_sitl.yaml
    (a budget SITL's pack can fly), and the planner/coordinator get their sections of it."""
    args = FleetArgs(backend="mavlink", sitl_config=str(ROOT / "config" / "fleet_sitl.yaml"))
    nodes = _nodes(args, tmp_path)
    sitl_scenario = str(ROOT / "config" / "scenarios" / "sitl_copter.yaml")
    assert {n.parameters["scenario_file"] for n in nodes} == {sitl_scenario}
    assert fleet_scenario(args) == load_scenario(sitl_scenario)
    by_name = {n.executable: n.parameters for n in nodes}
    assert by_name["planner"]["mode"] == "non_collaborative"
    assert by_name["coordinator"]["status_timeout_s"] == 3.0
    given = FleetArgs(backend="mavlink", sitl_config=args.sitl_config, scenario_file=SCENARIO, count=2)
    (flown,) = {n.parameters["scenario_file"] for n in _nodes(given, tmp_path)}
    assert load_scenario(flown).sensors == load_scenario(SCENARIO).sensors  # a scenario given wins


def test_the_runner_and_launch_arguments_start_a_new_mission_unless_told_to_resume(tmp_path: Path) -> None:
    """Every stateful node gets ``mission_id`` and ``new_mission`` (true unless ``resume:=true``)."""
    for resume, new in (("false", True), ("true", False)):
        nodes = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "mission_id": "m7", "resume": resume}), tmp_path)
        assert all((n.parameters["mission_id"], n.parameters["new_mission"]) == ("m7", new) for n in nodes
                   if n.executable != "web_view")  # the web view keeps no state of its own


def test_the_runner_and_launch_arguments_add_a_web_view_unless_no_web(tmp_path: Path) -> None:
    """``web_port`` (8080 by default) starts a web_view last, in the fleet's namespace; ``no_web`` none."""
    nodes = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "web_port": "0", "namespace": "fleetA"}), tmp_path)
    assert (nodes[-1].executable, nodes[-1].namespace) == ("web_view", "fleetA")
    assert nodes[-1].parameters == {"scenario_file": SCENARIO, "port": 0}
    assert _nodes(FleetArgs.from_strings({"scenario": SCENARIO}), tmp_path)[-1].parameters["port"] == 8080
    assert "web_view" not in [n.executable for n in _nodes(FleetArgs.from_strings(
        {"scenario": SCENARIO, "no_web": "true"}), tmp_path)]


def test_the_generations_argument_caps_the_planners_plans_and_empty_leaves_its_default(tmp_path: Path) -> None:
    def planner(values: dict) -> NodeEntry:
        nodes = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, **values}), tmp_path)
        return next(n for n in nodes if n.executable == "planner")

    assert planner({"generations": "20"}).parameters["generations"] == 20
    assert "generations" not in planner({}).parameters and "generations" not in planner({"generations": " "}).parameters


def test_a_fleet_namespace_holds_every_node_and_the_proxies_below_it(tmp_path: Path) -> None:
    nodes = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "namespace": "/fleetA", "record": "b"}), tmp_path)
    assert [n.namespace for n in nodes] == ["fleetA", "fleetA", "fleetA", "fleetA/uav_1", "fleetA/uav_2",
                                            "fleetA/uav_3", "fleetA", "fleetA"]  # ..., coordinator, web_view


def test_faults_parse_with_their_kind() -> None:
    """``UAV:SECONDS[:KIND]``, comma-separated, kind defaults to a vehicle failure."""
    assert parse_faults("uav_2:1200, uav_3:900:battery,uav_3:950:link") == {
        "uav_2": {"fail_at_s": 1200.0}, "uav_3": {"battery_fault_at_s": 900.0, "link_lost_at_s": 950.0}}


@pytest.mark.parametrize("values, message", [
    ({"uavs": "uav_1,uav_9"}, "uavs: uav_9 not in scenario"),
    ({"count": "7"}, "count: 7 but scenario"),
    ({"count": "two"}, "count: not an integer: 'two'"),
    ({"time_scale": "0"}, "time_scale: must be a number > 0"),
    ({"fail": "uav_2"}, "fail: 'uav_2' is not UAV:SECONDS[:KIND]"),
    ({"fail": "uav_2:10:boom"}, "kind 'boom' is not one of"),
    ({"fail": "uav_3:10", "count": "2"}, "fail: uav_3 not among the flown UAVs"),
    ({"resume": "yes"}, "resume: not true or false: 'yes'"),
    ({"web_port": "70000"}, "web_port: must be in 0..65535, not 70000"),
    ({"web_port": "http"}, "web_port: not an integer: 'http'"),
    ({"respawn": "1"}, "respawn: not true or false: '1'"),
    ({"respawn_delay": "-1"}, "respawn_delay: must be a number >= 0"),
    ({"generations": "-1"}, "generations: must be >= 0, not -1"),
    ({"generations": "many"}, "generations: not an integer: 'many'"),
])
def test_bad_arguments_name_the_argument(values: dict, message: str, tmp_path: Path) -> None:
    with pytest.raises(FleetError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _nodes(FleetArgs.from_strings({"scenario": SCENARIO, **values}), tmp_path)


def test_launch_files_declare_the_fleet_arguments() -> None:
    """Both launch files build their description from the module that declares ARGUMENTS."""
    names = {name for name, _, _ in ARGUMENTS}
    assert {"scenario", "uavs", "count", "time_scale", "fail", "record"} <= names
    for name, sitl in (("fleet_sim.launch.py", "False"), ("fleet_sitl.launch.py", "True")):
        text = (ROOT / "launch" / name).read_text()
        assert "from uav_fleet_planner.fleet.ros_launch import fleet_launch_description" in text
        assert f"fleet_launch_description(sitl={sitl})" in text


def test_a_supervised_fleet_respawns_all_but_the_proxies_unless_respawn_false(tmp_path: Path) -> None:
    """``respawn`` (on by default) marks recorder, sim_clock, planner, coordinator and web_view with
    the ``respawn_delay``; a uav_proxy that dies is a lost UAV and is not restarted."""
    nodes = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "record": "b", "respawn_delay": "0.5"}), tmp_path)
    assert {n.executable for n in nodes if n.respawn} == set(SUPERVISED)
    assert all(n.respawn_delay_s == 0.5 for n in nodes if n.respawn)
    assert not any(n.respawn for n in nodes if n.executable == "uav_proxy")
    off = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "record": "b", "respawn": "false"}), tmp_path)
    assert not any(n.respawn for n in off)


def test_a_fleet_in_a_namespace_keeps_its_own_clock(tmp_path: Path) -> None:
    """At the root the fleet uses /clock; in a namespace (given or pushed by a parent launch file)
    every simulated node has /clock remapped to <namespace>/clock; names stay relative."""
    assert not any(n.remappings for n in _nodes(FleetArgs(scenario_file=SCENARIO), tmp_path))
    args = FleetArgs.from_strings({"scenario": SCENARIO, "namespace": "fleetA"})
    for base, clock in (("", "/fleetA/clock"), ("/site2", "/site2/fleetA/clock")):
        nodes = _nodes(args, tmp_path, base)
        assert {n.remappings for n in nodes if n.executable != "web_view"} == {(("/clock", clock),)}
        assert [n.namespace for n in nodes][:3] == ["fleetA", "fleetA", "fleetA/uav_1"]
    pushed = _nodes(FleetArgs(scenario_file=SCENARIO), tmp_path, "fleetB")
    assert pushed[0].remappings == (("/clock", "/fleetB/clock"),) and pushed[0].full_name("fleetB") == "/fleetB/sim_clock"
    sitl = FleetArgs(backend="mavlink", sitl_config=str(ROOT / "config" / "fleet_sitl.yaml"), namespace="x", count=1)
    assert not any(n.remappings for n in _nodes(sitl, tmp_path))  # wall time: no clock


def test_fresh_start_forgets_each_nodes_state_once_so_a_respawn_resumes(tmp_path: Path, state_dir: Path) -> None:
    """A new mission's supervisor deletes the old state itself and starts the nodes with
    ``new_mission: false``: a node it restarts later resumes instead of forgetting again."""
    nodes = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "mission_id": "m1"}), tmp_path, "fleetZ")
    old = MissionStore.open("m1", "/fleetZ/planner")
    old.put("x", 1)
    old.close()
    assert (state_dir / "m1" / "fleetZ.planner.sqlite").exists()
    started = fresh_start(nodes, "fleetZ")
    assert not (state_dir / "m1" / "fleetZ.planner.sqlite").exists()
    assert all(n.parameters.get("new_mission") is not True for n in started)
    assert [n.name for n in started] == [n.name for n in nodes]
    resumed = _nodes(FleetArgs.from_strings({"scenario": SCENARIO, "mission_id": "m1", "resume": "true"}), tmp_path)
    assert fresh_start(resumed) == resumed  # resume: nothing forgotten
