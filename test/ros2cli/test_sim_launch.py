"""``ros2 launch`` of the simulated fleet, looked into with the real ros2cli, then Ctrl-C.

One launched fleet (two UAVs, recorded) is shared by the checks of this module; the checks that
do not need it come first, so it runs (and uses CPU) no longer than they need. The last test
finishes the mission and stops the launch with a group SIGINT, as a terminal does. Every command
is a line of docs/launch.md (:func:`documented`); the test adds only the small test scenario and
a free port for the operator page.
"""

from __future__ import annotations

import subprocess

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900), pytest.mark.xdist_group("ros2cli_sim_launch")]

LAUNCH = "ros2 launch uav_fleet_planner fleet_sim.launch.py count:=2 time_scale:=120.0 record:=out/bag"
#: test-only additions: the 30-sensor test scenario, the operator page on any free port, plans of 20 generations
EXTRA = " scenario:={scenario} web_port:=0 generations:=20"
NODES = {"/recorder", "/sim_clock", "/planner", "/uav_1/uav_proxy", "/uav_2/uav_proxy", "/coordinator", "/web_view"}
HELP = {"sim_clock": "ros2 run uav_fleet_planner sim_clock --help", "planner": "ros2 run uav_fleet_planner planner --help",
        "uav_proxy": "ros2 run uav_fleet_planner uav_proxy --help",
        "coordinator": "ros2 run uav_fleet_planner coordinator --help",
        "recorder": "ros2 run uav_fleet_planner recorder --help", "web_view": "ros2 run uav_fleet_planner web_view --help",
        "fleet": "ros2 run uav_fleet_planner fleet --help"}


@pytest.fixture(scope="module")
def fleet(ros2):
    launched = ros2.start(ros2.documented(LAUNCH) + EXTRA.format(scenario=ros2.scenario), ros2.cwd / "launch.log")
    try:
        launched.wait_for(r"\[recorder\]: first message on /fleet/plan")
        yield launched
    finally:
        launched.close()


def test_show_args_lists_every_fleet_argument(ros2) -> None:
    from uav_fleet_planner.fleet.description import ARGUMENTS

    out = ros2.run(ros2.documented("ros2 launch uav_fleet_planner fleet_sim.launch.py --show-args")).stdout
    for name, default, _ in ARGUMENTS:
        assert f"'{name}':" in out, out
    assert "(default: 'true')" in out.split("'respawn':")[1].split("'respawn_delay':")[0]


def test_a_bad_launch_argument_is_one_error_line_naming_it(ros2) -> None:
    done = ros2.run("ros2 launch uav_fleet_planner fleet_sim.launch.py count:=two respawn_delay:=-1", check=False)
    errors = [line for line in (done.stdout + done.stderr).splitlines() if "[ERROR]" in line]
    assert done.returncode != 0 and errors == [
        "[ERROR] [launch]: Caught exception in launch (see debug for traceback): fleet: count: not an integer: 'two'"]


def test_ros2_run_help_of_every_executable(ros2) -> None:
    """``ros2 run uav_fleet_planner X --help`` prints X's usage and exits 0, for every executable."""
    procs = {x: subprocess.Popen(["bash", "-c", ros2.documented(line)], env=ros2.env, cwd=ros2.cwd,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for x, line in HELP.items()}
    outs = {x: p.communicate(timeout=120)[0] for x, p in procs.items()}
    for x, p in procs.items():
        assert p.returncode == 0 and "usage" in outs[x].lower(), (x, outs[x][-2000:])
    assert "time_scale" in outs["sim_clock"] and "bag_path" in outs["recorder"] and "--respawn-delay" in outs["fleet"]


def test_interface_show(ros2) -> None:
    msg = ros2.run(ros2.documented("ros2 interface show uav_fleet_msgs/msg/FleetPlan")).stdout
    assert "uint32 plan_id" in msg and "Route[] routes" in msg and "string[] abandoned_reasons" in msg, msg
    srv = ros2.run(ros2.documented("ros2 interface show uav_fleet_msgs/srv/Replan")).stdout
    request, response = srv.split("\n---\n")
    assert "string[] dropped_uav_ids" in request and "bool success" in response, srv


def test_node_list_and_info(ros2, fleet) -> None:
    out = ros2.until(ros2.documented("ros2 node list"), lambda o: NODES <= set(o.split()))
    assert not {n for n in out.split() if n.startswith("/fleet")}, out  # nothing in a namespace
    info = ros2.until(ros2.documented("ros2 node info /planner"), lambda o: "/planner/replan" in o)
    assert "/fleet/plan: uav_fleet_msgs/msg/FleetPlan" in info.split("Publishers:")[1].split("Service Servers:")[0]
    assert "/planner/replan: uav_fleet_msgs/srv/Replan" in info.split("Service Servers:")[1], info


def test_topic_list_info_and_echo_of_latched_topics(ros2, fleet) -> None:
    wanted = {"/clock", "/fleet/plan", "/fleet/progress", "/fleet/network", "/uav_1/route", "/uav_2/status",
              "/diagnostics"}  # discovered one by one
    topics = set(ros2.until(ros2.documented("ros2 topic list"), lambda o: wanted <= set(o.split())).split())
    assert wanted <= topics, topics
    info = ros2.until(ros2.documented("ros2 topic info /fleet/plan --verbose"), lambda o: "Node name: planner" in o)
    assert "Type: uav_fleet_msgs/msg/FleetPlan" in info and "Node name: planner" in info, info
    assert "Durability: TRANSIENT_LOCAL" in info.split("Publisher count")[1], info
    plan = ros2.message(ros2.documented("ros2 topic echo --once /fleet/plan"))
    assert plan["scenario_name"] == "mission_test" and [r["uav_id"] for r in plan["routes"]] == ["uav_1", "uav_2"]
    progress = ros2.message(ros2.documented("ros2 topic echo --once /fleet/progress"))
    assert progress["total"] == 30 and sorted(progress["active_uavs"] + progress["dropped_uavs"]) == ["uav_1", "uav_2"]


def test_param_describe_get_set_and_dump(ros2, fleet) -> None:
    describe = ros2.until(ros2.documented("ros2 param describe /planner mode"), lambda o: "Parameter name: mode" in o)
    assert "Type: string" in describe and "collaborative" in describe, describe
    assert ros2.run(ros2.documented("ros2 param get /planner mode")).stdout.strip() == "String value is: collaborative"
    refused = ros2.run(ros2.documented("ros2 param set /planner mode foo"), check=False)
    reason = refused.stdout + refused.stderr
    assert "Setting parameter failed: mode: 'foo' is not one of collaborative, non_collaborative" in reason, reason
    assert ros2.run(ros2.documented("ros2 param get /planner mode")).stdout.strip() == "String value is: collaborative"
    assert ros2.run(ros2.documented("ros2 param set /sim_clock time_scale 240.0")).stdout.strip() == "Set parameter successful"
    assert ros2.run("ros2 param get /sim_clock time_scale").stdout.strip() == "Double value is: 240.0"
    dump = yaml.safe_load(ros2.run(ros2.documented("ros2 param dump /planner")).stdout)
    params = dump["/planner"]["ros__parameters"]
    assert params["mode"] == "collaborative" and params["use_sim_time"] is True and params["seed"] == 0
    assert params["scenario_file"].endswith(".yaml") and params["new_mission"] is False


def test_replan_naming_an_unknown_uav_is_refused(ros2, fleet) -> None:
    call = 'ros2 service call /planner/replan uav_fleet_msgs/srv/Replan "{dropped_uav_ids: [uav_99], reason: operator}"'
    out = ros2.run(ros2.documented(call), timeout=90).stdout
    # the launched fleet signs its traffic (key_file:=auto): the CLI's request carries no tag
    assert "success=False" in out and "refused: authentication missing" in out.split("response:")[1], out


def test_mission_finishes_then_ctrl_c_ends_every_node_with_exit_0_and_closes_the_bag(ros2, fleet) -> None:
    """Last of the module: the mission finishes with nothing pending or assigned; then a SIGINT to
    the launch's process group ends every node cleanly before launch's SIGTERM escalation."""
    echo = ros2.documented("ros2 topic echo --once /fleet/progress")
    progress = ros2.message(echo, lambda o: "finished: true" in o, timeout=300)
    assert progress["pending"] == 0 and progress["assigned"] == 0
    assert progress["collected"] + progress["abandoned"] == progress["total"] == 30
    assert fleet.interrupt() == 0, fleet.text()[-4000:]
    text = fleet.text()
    assert text.count("process has finished cleanly") == len(NODES), text[-4000:]
    assert "SIGTERM" not in text and "Traceback" not in text and "process has died" not in text, text[-4000:]
    meta = yaml.safe_load((ros2.cwd / "out" / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/fleet/plan"] >= 1 and counts["/fleet/progress"] >= 1 and counts["/uav_1/status"] > 0
