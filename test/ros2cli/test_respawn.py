"""A supervised fleet under ``ros2 launch``: planner and coordinator killed with SIGKILL come back
by themselves and the mission finishes; the whole graph killed resumes with ``resume:=true``."""

from __future__ import annotations

import os
import signal

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

LAUNCH = "ros2 launch uav_fleet_planner fleet_sim.launch.py count:=2 time_scale:=120.0 record:=out/bag"
RESUME = "ros2 launch uav_fleet_planner fleet_sim.launch.py count:=2 time_scale:=120.0 resume:=true"
#: test-only additions: the 30-sensor scenario, no operator page, plans of 20 generations; SLOW keeps the mission going
#: while nodes are killed (sped up again with the page's ``ros2 param set``)
EXTRA = " scenario:={scenario} no_web:=true generations:=20"
SLOW = " time_scale:=2.0"
SPEED_UP = "ros2 param set /sim_clock time_scale 240.0"
ECHO = "ros2 topic echo --once /fleet/progress"


def finished(ros2) -> dict:
    """The final /fleet/progress, checked: every sensor collected by one UAV or abandoned with a reason."""
    p = ros2.message(ros2.documented(ECHO), lambda o: "finished: true" in o, timeout=300)
    assert p["pending"] == 0 and p["assigned"] == 0 and p["collected"] + p["abandoned"] == p["total"] == 30, p
    for s in p["sensors"]:
        assert (s["state"] == 2 and s["uav_id"]) or (s["state"] == 3 and s["reason"]), s
    return p


def test_killed_planner_then_coordinator_respawn_and_the_mission_finishes(ros2) -> None:
    fleet = ros2.start(ros2.documented(LAUNCH) + EXTRA.format(scenario=ros2.scenario) + SLOW,
                       ros2.cwd / "respawn.log")
    try:
        fleet.wait_for(r"uav_proxy\]: taking off: plan 0", count=2)
        planner = fleet.pid_of(r"planner-\d+")
        os.kill(planner, signal.SIGKILL)
        fleet.wait_for(r"\[planner-\d+\]: process has died .*exit code -9")
        assert fleet.pid_of(r"planner-\d+", count=2) != planner
        fleet.wait_for(r"\[planner\]: resumed with plan")
        coordinator = fleet.pid_of(r"coordinator-\d+")
        os.kill(coordinator, signal.SIGKILL)
        assert fleet.pid_of(r"coordinator-\d+", count=2) != coordinator
        fleet.wait_for(r"\[coordinator\]: resumed: plan")
        assert ros2.message(ros2.documented(ECHO))["finished"] is False, "killed mid-mission"
        # the new ros2 process may not see /sim_clock at once ("Node not found" under load): again until set
        ros2.until(ros2.documented(SPEED_UP), lambda o: "Set parameter successful" in o)
        finished(ros2)
        assert fleet.interrupt() == 0, fleet.text()[-3000:]
    finally:
        fleet.close()


def test_the_whole_graph_killed_resumes_with_resume_true(ros2) -> None:
    extra = EXTRA.format(scenario=ros2.scenario)
    first = ros2.start(ros2.documented(LAUNCH) + extra + SLOW + " mission_id:=whole", ros2.cwd / "whole.log")
    try:
        first.wait_for(r"uav_proxy\]: taking off: plan 0", count=2)
        assert ros2.message(ros2.documented(ECHO))["finished"] is False
    finally:
        first.kill()  # SIGKILL to the launch and every node at once
    again = ros2.start(ros2.documented(RESUME) + extra + " mission_id:=whole", ros2.cwd / "resumed.log")
    try:
        again.wait_for(r"\[planner\]: resumed with plan")
        finished(ros2)
        assert again.interrupt() == 0, again.text()[-3000:]
    finally:
        again.close()
