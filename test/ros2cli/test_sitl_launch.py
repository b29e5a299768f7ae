"""``ros2 launch`` of the SITL fleet against a real ArduCopter SITL (see test/sitl/conftest.py for
how the binary is found): the MAVLink proxy connects, uploads its route and the vehicle takes off;
a Ctrl-C then stops the fleet with exit 0. The test gives the launch a copy of
config/fleet_sitl.yaml with a free SITL instance's port (``sitl_config:=``)."""

from __future__ import annotations

import importlib.util
import socket

import pytest
import yaml

from uav_fleet_planner.core.scenario import load_scenario

pytestmark = [pytest.mark.ros, pytest.mark.sitl, pytest.mark.slow, pytest.mark.timeout(900)]


def _sitl_support(root):
    spec = importlib.util.spec_from_file_location("sitl_support", root / "test" / "sitl" / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _free_instance() -> int:
    """A SITL instance number whose TCP ports (5760 + 10 i .. 5763 + 10 i) are free on loopback now."""
    for instance in range(40, 400):
        try:
            for port in range(5760 + 10 * instance, 5764 + 10 * instance):
                with socket.socket() as s:
                    s.bind(("127.0.0.1", port))
        except OSError:
            continue
        return instance
    raise AssertionError("no free SITL instance ports")


def test_sitl_launch_connects_uploads_and_takes_off_then_ctrl_c(ros2) -> None:
    sitl = _sitl_support(ros2.root)
    binary, why = sitl.sitl_binary()
    if binary is None:
        print(f"SKIP: {why}")
        pytest.skip(why)
    config = yaml.safe_load((ros2.root / "config" / "fleet_sitl.yaml").read_text())
    scenario = ros2.root / config["/**"]["ros__parameters"]["scenario_file"]
    config["/**"]["ros__parameters"]["scenario_file"] = str(scenario)
    sc = load_scenario(scenario)
    lat, lon = sc.to_geodetic(sc.uavs[0].start_x, sc.uavs[0].start_y)
    vehicle = sitl.Sitl(binary, _free_instance(), 1, (lat, lon, sc.origin_alt), ros2.cwd / "sitl")
    config["/uav_1/uav_proxy"]["ros__parameters"]["connection"] = f"tcp:127.0.0.1:{vehicle.port}"
    path = ros2.cwd / "fleet_sitl.yaml"
    path.write_text(yaml.safe_dump(config))
    launched = ros2.start(ros2.documented("ros2 launch uav_fleet_planner fleet_sitl.launch.py uavs:=uav_1")
                          + f" sitl_config:={path} no_web:=true", ros2.cwd / "sitl_launch.log")
    try:
        launched.wait_for(r"uav_proxy\]: taking off: plan 0", timeout=240)
        wanted = {"/planner", "/coordinator", "/uav_1/uav_proxy"}  # discovered one by one
        nodes = set(ros2.until("ros2 node list", lambda o: wanted <= set(o.split())).split())
        assert wanted <= nodes and "/sim_clock" not in nodes, nodes
        status = ros2.message("ros2 topic echo --once /uav_1/status")
        assert status["uav_id"] == "uav_1" and status["plan_id"] == 0, status
        assert launched.interrupt() == 0, launched.text()[-3000:]
        text = launched.text()
        assert text.count("process has finished cleanly") == 3 and "SIGTERM" not in text, text[-3000:]
    finally:
        launched.close()
        vehicle.stop()
