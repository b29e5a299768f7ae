"""The installed ``fleet`` executable: it starts the described graph as processes, flies it (round a
no-fly zone, inside a geofence) and records it."""

from __future__ import annotations

import itertools
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from uav_fleet_planner.core.plan import TURN_POINT_CP_ID
from uav_fleet_planner.fleet.description import FleetArgs, fleet_nodes, fleet_scenario
from uav_fleet_planner.fleet.runner import command, ros_value
from uav_fleet_planner.nodes.recorder import msg_folder
from uav_fleet_planner.recording.bag import read_bag, typestore

ROOT = Path(__file__).resolve().parents[2]
#: the planner's plans end after 20 generations (no test here checks their quality): seconds of CPU less
QUICK = ["--generations", "20"]
FLEET = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner" / "fleet"
SCENARIO = str(ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml")


def test_commands_carry_every_parameter_of_the_description() -> None:
    """Each ``-p name:=value`` reads back (as YAML, the way rcl parses it) as the described value."""
    args = FleetArgs(scenario_file=SCENARIO, record="/tmp/x y", faults={"uav_1": {"fail_at_s": 10.0}})
    for entry in fleet_nodes(args, fleet_scenario(args), SCENARIO):
        cmd = command(entry, Path("/bin"))
        assert cmd[:4] == [f"/bin/{entry.executable}", "--ros-args", "-r", f"__node:={entry.name}"]
        assert (f"__ns:=/{entry.namespace}" in cmd) == bool(entry.namespace)
        given = dict(cmd[i + 1].split(":=", 1) for i, c in enumerate(cmd) if c == "-p")
        assert {k: yaml.safe_load(v) for k, v in given.items()} == entry.parameters
    assert [ros_value(v) for v in (True, 3, 2.0, "", "007")] == ["true", "3", "2.0", '""', '"007"']


def free_tcp_port() -> int:
    """A TCP port free on loopback now (tests run in parallel: not the default 8080)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def kill_group(fleet: subprocess.Popen) -> None:
    """SIGKILL to ``fleet`` and every node it started (its own session): a failed test leaves no node
    running on this worker's domain, where it would disturb the tests after it."""
    try:
        os.killpg(fleet.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    fleet.wait(timeout=30)


#: A wall between the western clump of sensors and uav_1's start on one side and the dock
#: (1000, 1000) on the other, clear of every sensor: uav_1 cannot reach the dock without a detour.
ZONE = ((690.0, 150.0), (750.0, 150.0), (750.0, 1850.0), (690.0, 1850.0))
FENCE = ((20.0, 20.0), (1980.0, 20.0), (1980.0, 1980.0), (20.0, 1980.0))


def _inside(x: float, y: float, square: tuple[tuple[float, float], ...]) -> bool:
    (x0, y0), (x1, y1) = square[0], square[2]
    return x0 < x < x1 and y0 < y < y1


def test_fleet_flies_two_uavs_round_a_zone_with_a_failure_and_records_the_mission(tmp_path: Path) -> None:
    """``fleet --count 2 --fail uav_2:300 --namespace fleetA --record BAG --exit-when-finished`` on
    the mission scenario with a geofence and a no-fly wall across uav_1's way to the dock: 7
    processes under /fleetA (the web_view printing its URL among them), a re-plan, and a rosbag2
    (MCAP) holding plans, routes, paths, statuses, progress and markers; the plan has turn points,
    every recorded pose keeps out of the wall and inside the fence, and ``fleet/markers`` carries
    the fence and the zone."""
    scenario = yaml.safe_load(Path(SCENARIO).read_text())
    scenario["geofence"] = {"polygon": [list(p) for p in FENCE]}
    scenario["no_fly"] = [{"polygon": [list(p) for p in ZONE]}]
    scenario_file = tmp_path / "zoned.yaml"
    scenario_file.write_text(yaml.safe_dump(scenario))
    bag, port = tmp_path / "bag", free_tcp_port()
    run = subprocess.run([str(FLEET), "--scenario", str(scenario_file), "--count", "2", "--fail", "uav_2:300", *QUICK,
                          "--time-scale", "100", "--namespace", "fleetA", "--record", str(bag),
                          "--web-port", str(port), "--exit-when-finished"],
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "fleet: mission finished:" in run.stdout and "dropped UAVs: uav_2" in run.stdout, run.stdout[-2000:]
    assert f"fleet: operator page at http://127.0.0.1:{port}/" in run.stdout
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["relative_file_paths"] == ["bag.mcap"]
    contents = read_bag(bag, typestore(msg_folder()))
    assert sorted(t for t in contents.types if t.startswith("/fleetA/uav_")) == sorted(
        f"/fleetA/{u}/{n}" for u in ("uav_1", "uav_2")
        for n in ("route", "path", "status", "pose", "battery", "sensor_hello", "sensor_data"))
    assert contents.types["/fleetA/fleet/plan"] == "uav_fleet_msgs/msg/FleetPlan"
    plans = [m for _, m in contents.messages["/fleetA/fleet/plan"]]
    # a plan published again under its own id (a fallback plan adopted by the planner) is the same plan
    assert [k for k, _ in itertools.groupby(p.plan_id for p in plans)] == [0, 1], \
        "the first plan and the re-plan after uav_2 failed"
    assert [r.uav_id for r in plans[0].routes] == ["uav_1", "uav_2"] and plans[0].routes[0].waypoints
    per_uav = [m.collected_priority for m in plans[0].metrics]
    assert all(p > 0 for p in per_uav) and sum(per_uav) == pytest.approx(plans[0].collected_priority)
    assert contents.count("/fleetA/uav_1/route") == 2 and contents.count("/fleetA/uav_1/path") == 2
    assert contents.count("/fleetA/fleet/markers") == 2
    assert contents.count("/fleetA/uav_1/status") > 20 and contents.count("/fleetA/uav_1/pose") > 20
    assert contents.count("/fleetA/uav_1/sensor_data") >= 1
    assert contents.messages["/fleetA/fleet/progress"][-1][1].finished
    states = [m.state for _, m in contents.messages["/fleetA/uav_2/status"]]
    assert 6 in states, "uav_2's FAILED status is in the bag"
    assert sum(meta_t["message_count"] for meta_t in meta["topics_with_message_count"]) == meta["message_count"] \
        == sum(len(v) for v in contents.messages.values())
    turns = [w for r in plans[0].routes for w in r.waypoints if w.cp_id == TURN_POINT_CP_ID]
    assert turns and all(len(w.sensor_ids) == 0 and w.departure_s == w.arrival_s for w in turns)
    poses = [(m.pose.position.x, m.pose.position.y) for topic in ("/fleetA/uav_1/pose", "/fleetA/uav_2/pose")
             for _, m in contents.messages[topic]]
    assert len(poses) > 40
    assert not [p for p in poses if _inside(*p, ZONE)], "a UAV flew into the no-fly zone"
    assert all(_inside(*p, FENCE) for p in poses), "a UAV left the geofence"
    markers = [m for _, arr in contents.messages["/fleetA/fleet/markers"] for m in arr.markers]
    assert {"geofence", "no_fly"} <= {m.ns for m in markers}


def test_bad_arguments_exit_2_with_one_line_naming_the_argument(tmp_path: Path) -> None:
    for extra, message in ((["--uavs", "uav_9"], "uavs: uav_9 not in scenario"),
                           (["--fail", "uav_2"], "fail: 'uav_2' is not UAV:SECONDS[:KIND]"),
                           (["--scenario", str(tmp_path / "none.yaml")], "none.yaml: cannot read")):
        run = subprocess.run([str(FLEET), "--scenario", SCENARIO, *extra],
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and run.stderr.strip().count("\n") == 0, run.stderr
        assert run.stderr.startswith("fleet: error: ") and message in run.stderr


def test_sigint_stops_every_node_and_closes_the_bag(tmp_path: Path) -> None:
    """Ctrl-C (SIGINT) to ``fleet``: every node exits, the recorder last, and the bag is complete."""
    log = tmp_path / "fleet.log"
    with log.open("w") as out:
        fleet = subprocess.Popen([str(FLEET), "--scenario", SCENARIO, "--count", "1", *QUICK, "--time-scale", "20",
                                  "--record", str(tmp_path / "bag"), "--web-port", str(free_tcp_port())], stdout=out, stderr=subprocess.STDOUT,
                                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),  # as from `cmd &`
                                 start_new_session=True)
        try:
            # the recorder has the latched plan and route in its bag (its DDS discovery of the
            # planner can end after the proxy's: CI once sent SIGINT before it had them)
            awaited = ("taking off: plan 0", "[recorder]: first message on /fleet/plan",
                       "[recorder]: first message on /uav_1/route")
            deadline = time.monotonic() + 120
            while not all(a in log.read_text() for a in awaited) and time.monotonic() < deadline:
                assert fleet.poll() is None, log.read_text()[-2000:]
                time.sleep(0.2)
            assert all(a in log.read_text() for a in awaited), log.read_text()[-2000:]
            children = [int(p) for p in subprocess.run(["pgrep", "-P", str(fleet.pid)], capture_output=True,
                                                       text=True).stdout.split()]
            assert len(children) == 6, "recorder, sim_clock, planner, one proxy, coordinator, web_view"
            fleet.send_signal(signal.SIGINT)
            assert fleet.wait(timeout=60) == 0, log.read_text()[-2000:]
            for pid in children:  # gone by themselves, before the clean-up below
                with pytest.raises(ProcessLookupError):
                    os.kill(pid, 0)
        finally:
            kill_group(fleet)
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/fleet/plan"] == 1 and counts["/uav_1/route"] == 1 and counts["/uav_1/status"] > 0


@pytest.mark.slow
def test_a_killed_planner_is_restarted_by_the_runner_and_the_mission_finishes(tmp_path: Path, ros_graph) -> None:
    """``fleet`` supervises: the planner killed with SIGKILL after take-off (on a slow clock) is started
    again after the respawn delay and resumes its plan; sped up, the mission finishes with nothing
    pending or assigned."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    log = tmp_path / "fleet.log"

    def wait_for(text: str) -> None:
        deadline = time.monotonic() + 240
        while text not in log.read_text():
            assert fleet.poll() is None and time.monotonic() < deadline, log.read_text()[-3000:]
            time.sleep(0.2)

    with log.open("w") as out:
        fleet = subprocess.Popen([str(FLEET), "--scenario", SCENARIO, "--count", "1", *QUICK, "--time-scale", "4",
                                  "--no-web", "--respawn-delay", "0.5", "--exit-when-finished"],
                                 stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            wait_for("taking off: plan 0")
            children = subprocess.run(["pgrep", "-P", str(fleet.pid)], capture_output=True, text=True).stdout.split()
            (planner,) = [int(p) for p in children  # the interpreter, then the script
                          if any(a.endswith(b"/planner") for a in Path(f"/proc/{p}/cmdline").read_bytes().split(b"\0")[:2])]
            os.kill(planner, signal.SIGKILL)
            wait_for("[planner]: resumed with plan 0")
            client = AsyncParameterClient(ros_graph.add(Node("speed_up", context=ros_graph.context)), "/sim_clock")
            assert client.wait_for_services(timeout_sec=30)
            future = client.set_parameters([Parameter("time_scale", value=400.0)])
            assert ros_graph.spin_until(future.done, timeout=30) and future.result().results[0].successful
            assert fleet.wait(timeout=180) == 0, log.read_text()[-3000:]
        finally:
            kill_group(fleet)
    text = log.read_text()
    assert "fleet: /planner exited with -9; restarting it in 0.5 s" in text and "fleet: /planner restarted" in text
    assert "fleet: mission finished: 30 collected, 0 abandoned of 30; dropped UAVs: none" in text, text[-2000:]
