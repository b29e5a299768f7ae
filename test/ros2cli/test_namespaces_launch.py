"""The launch file composes: the page's parent launch file includes the fleet twice, under two
pushed namespaces, and both fly on one domain without crosstalk (each on its own clock; a
failure in fleet A re-plans A only)."""

from __future__ import annotations

import re

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

#: test-only additions, passed down to both included fleets: the 30-sensor scenario, a fast clock, plans of
#: 20 generations
EXTRA = " scenario:={scenario} time_scale:=100.0 generations:=20"


def parent_launch_file(ros2) -> str:
    """The page's ``two_fleets.launch.py``, as written there."""
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", ros2.doc.read_text(), re.S) if "two_fleets" in b]
    return block


ECHO = {"fleetA": "ros2 topic echo --once /fleetA/fleet/progress", "fleetB": "ros2 topic echo --once /fleetB/fleet/progress"}


def progress(ros2, fleet: str) -> dict:
    command = ros2.documented(ECHO[fleet]) if fleet == "fleetA" else ECHO[fleet]
    return ros2.message(command, lambda o: "finished: true" in o, timeout=300)


def test_two_fleets_included_under_two_pushed_namespaces_fly_without_crosstalk(ros2) -> None:
    (ros2.cwd / "two_fleets.launch.py").write_text(parent_launch_file(ros2))
    launched = ros2.start(ros2.documented("ros2 launch two_fleets.launch.py") + EXTRA.format(scenario=ros2.scenario),
                          ros2.cwd / "two_fleets.log")
    try:
        launched.wait_for(r"\[fleet[AB]\.uav_\d\.uav_proxy\]: taking off: plan 0", count=4, timeout=300)
        wanted = {f"/{f}/{t}" for f in ("fleetA", "fleetB")
                  for t in ("fleet/plan", "fleet/progress", "clock", "uav_1/route", "uav_2/status")}
        topics = set(ros2.until("ros2 topic list", lambda o: wanted <= set(o.split())).split())
        assert not {t for t in topics if not t.startswith(("/fleetA/", "/fleetB/"))} - {"/rosout", "/parameter_events",
                                                                                      "/diagnostics"}, topics
        expected = {"/fleetA/planner", "/fleetA/coordinator", "/fleetA/sim_clock", "/fleetA/uav_1/uav_proxy",
                    "/fleetB/planner", "/fleetB/coordinator", "/fleetB/uav_2/uav_proxy"}
        nodes = set(ros2.until("ros2 node list", lambda o: expected <= set(o.split())).split())
        assert expected <= nodes, nodes
        a = progress(ros2, "fleetA")
        b = progress(ros2, "fleetB")
        assert a["dropped_uavs"] == ["uav_2"] and not b["dropped_uavs"], (a["dropped_uavs"], b["dropped_uavs"])
        for p in (a, b):
            assert p["pending"] == 0 and p["assigned"] == 0 and p["collected"] > 0
        plan_b = ros2.message("ros2 topic echo --once /fleetB/fleet/plan", lambda o: "plan_id:" in o)
        assert plan_b["plan_id"] == 0, plan_b["plan_id"]  # B never re-planned
        assert launched.interrupt() == 0, launched.text()[-3000:]
        assert "Traceback" not in launched.text()
    finally:
        launched.close()
