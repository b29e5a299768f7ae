"""The built workspace: installed executables, the interface package, and the planner as a process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"


@pytest.mark.parametrize("exe", ["planner", "uav_proxy", "coordinator", "sim_clock", "web_view", "recorder", "fleet",
                                 "uav-fleet"])
def test_console_scripts_are_installed_where_ros2_run_looks(exe: str) -> None:
    path = LIB / exe
    assert path.is_file(), f"{path} missing: run `make setup`"
    assert os.access(path, os.X_OK)


def test_node_executables_start_with_the_signals_blocked_and_the_cli_does_not() -> None:
    """setup.py runs the nodes' interpreter through ``env --block-signal`` (``nodes/entry.py`` unblocks);
    the ``uav-fleet`` CLI has no such entry point and keeps the plain shebang, so Ctrl-C is never held there."""
    for exe in ("planner", "uav_proxy", "coordinator", "sim_clock", "web_view", "recorder", "fleet", "uav-fleet"):
        first = (LIB / exe).read_text().splitlines()[0]
        blocked = "#!/usr/bin/env -S --block-signal=INT --block-signal=TERM "
        assert first.startswith(blocked) == (exe != "uav-fleet"), (exe, first)
        assert Path(first.split()[-1]).name.startswith("python"), (exe, first)


def test_colcon_finds_both_packages_with_the_documented_command() -> None:
    out = subprocess.run([sys.executable, "-m", "colcon", "list", "--base-paths", ".", "msg_defs"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    names = sorted(line.split()[0] for line in out.splitlines() if line.strip())
    assert names == ["uav_fleet_msgs", "uav_fleet_planner"]


def test_interface_package_imports_and_serialises() -> None:
    from rclpy.serialization import deserialize_message, serialize_message

    from uav_fleet_msgs.msg import FleetPlan, Route, UavStatus
    from uav_fleet_msgs.srv import Replan

    msg = FleetPlan(plan_id=7, mode="collaborative", routes=[Route(uav_id="uav_2")],
                    abandoned_sensor_ids=[3], abandoned_reasons=["not enough battery in the fleet"])
    back = deserialize_message(serialize_message(msg), FleetPlan)
    assert back.plan_id == 7 and back.routes[0].uav_id == "uav_2" and list(back.abandoned_sensor_ids) == [3]
    assert UavStatus.LOST == 7 and hasattr(Replan, "Request")


def _run_planner(*ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([str(LIB / "planner"), "--ros-args", *ros_args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_installed_planner_publishes_routes_and_stops_on_sigint(ros_graph) -> None:
    from rclpy.node import Node

    from uav_fleet_msgs.msg import FleetPlan, Route
    from uav_fleet_planner.nodes import interfaces as itf

    listener = ros_graph.add(Node("packaging_listener", context=ros_graph.context))
    plans: list[FleetPlan] = []
    routes: list[Route] = []
    listener.create_subscription(FleetPlan, itf.FLEET_PLAN, plans.append, itf.LATCHED)
    listener.create_subscription(Route, itf.uav_topic("uav_1", "route"), routes.append, itf.LATCHED)
    proc = _run_planner("--params-file", str(ROOT / "config" / "planner.yaml"), "-p", "generations:=5")
    try:
        ros_graph.spin_until(lambda: (plans and routes) or proc.poll() is not None, timeout=180)
        assert plans and routes, f"no plan from the planner process: {proc.poll()=}"
        assert plans[0].scenario_name == "mount_dandenong_128"
        assert len(plans[0].routes) == 4 and routes[0].uav_id == "uav_1" and routes[0].waypoints
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=10)  # a hang on SIGINT fails here; the exit time itself is load-dependent
    finally:
        if proc.poll() is None:
            proc.kill()
        print(proc.communicate()[0])
    assert code == 0


@pytest.mark.parametrize("content, field", [
    (None, "cannot read"),
    ("name: broken\nuavs: [\n", "line"),
    ("name: x\nbounds: {x_min: 0, x_max: 10, y_min: 0, y_max: 10}\n", "origin"),
])
def test_planner_exits_nonzero_naming_the_bad_scenario(tmp_path: Path, content: str | None, field: str) -> None:
    path = tmp_path / "scenario.yaml"
    if content is not None:
        path.write_text(content)
    proc = _run_planner("-p", f"scenario_file:={path}")
    out, _ = proc.communicate(timeout=180)  # bounds the wait only: a loaded machine starts Python slowly
    assert proc.returncode != 0
    assert str(path) in out and field in out, out


def test_installed_cli_plans_a_scenario_to_json(tmp_path: Path) -> None:
    from uav_fleet_planner.core.plan import check_plan, plan_from_json
    from uav_fleet_planner.core.scenario import load_scenario

    scenario = ROOT / "test" / "core" / "fixtures" / "tiny.yaml"
    out = tmp_path / "plan.json"
    result = subprocess.run([str(LIB / "uav-fleet"), "plan", str(scenario), "--generations", "20", "--out", str(out)],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "Visited sensors" in result.stdout
    assert check_plan(load_scenario(scenario), plan_from_json(out.read_text())) == []
