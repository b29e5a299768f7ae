"""The page's fleet by hand: ``ros2 run`` of sim_clock, planner, coordinator and a uav_proxy, each
its own process as in its own terminal; the clock ticks, the plan is latched, the UAV takes off,
and Ctrl-C ends each with exit 0. The test adds the page's ``-p scenario_file:=`` (its small scenario)
and, to the planner, ``-p generations:=20``."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

BY_HAND = {
    "sim_clock": ("ros2 run uav_fleet_planner sim_clock --ros-args -p time_scale:=60.0", ""),
    "planner": ("ros2 run uav_fleet_planner planner --ros-args -p use_sim_time:=true",
                " -p scenario_file:={} -p generations:=20"),
    "coordinator": ("ros2 run uav_fleet_planner coordinator --ros-args -p use_sim_time:=true", " -p scenario_file:={}"),
    "uav_proxy": ("ros2 run uav_fleet_planner uav_proxy --ros-args -r __ns:=/uav_1 -p use_sim_time:=true",
                  " -p scenario_file:={}"),
}


def test_a_fleet_started_node_by_node_with_ros2_run(ros2) -> None:
    started = {name: ros2.start(ros2.documented(line) + extra.format(ros2.scenario), ros2.cwd / f"{name}.log")
               for name, (line, extra) in BY_HAND.items()}
    try:
        clock = ros2.message(ros2.documented("ros2 topic echo --once /clock"))
        assert clock["clock"]["sec"] >= 0 and set(clock["clock"]) == {"sec", "nanosec"}, clock
        started["uav_proxy"].wait_for(r"taking off: plan 0", timeout=240)
        wanted = {"/sim_clock", "/planner", "/coordinator", "/uav_1/uav_proxy"}  # discovered one by one
        nodes = set(ros2.until("ros2 node list", lambda o: wanted <= set(o.split())).split())
        assert wanted <= nodes, nodes
        plan = ros2.message("ros2 topic echo --once /fleet/plan")
        assert [r["uav_id"] for r in plan["routes"]] == ["uav_1", "uav_2", "uav_3"]
        for name, proc in started.items():
            assert proc.interrupt() == 0, (name, proc.text()[-2000:])
            assert "Traceback" not in proc.text(), proc.text()[-2000:]
    finally:
        for proc in started.values():
            proc.close()
