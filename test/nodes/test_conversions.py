"""The coordinator's and the proxy's message conversions, without a ROS graph."""

from __future__ import annotations

import pytest

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from uav_fleet_msgs.msg import FleetPlan, Route, RouteWaypoint, SensorNetwork, SensorNode, UavStatus

from uav_fleet_planner.backends.outcomes import Upload
from uav_fleet_planner.core.inputs import StatusVerdict
from uav_fleet_planner.core.mission.ledger import SensorLedger, SensorState
from uav_fleet_planner.core.vehicle import VehicleState
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.plan_io import abandoned_of, route_legs


def test_progress_of_a_ledger() -> None:
    ledger = SensorLedger.from_sensor_ids([1, 2, 3])
    ledger.apply_plan(0, {"uav_1": [1, 2]}, {3: "too far"})
    ledger.mark_collected("uav_1", [1], 12.5)
    msg = itf.progress_msg(ledger, ["uav_1", "uav_2"], {"uav_2": "silent"}, False, Time(sec=7))
    assert (msg.plan_id, msg.total, msg.pending, msg.assigned, msg.collected, msg.abandoned) == (0, 3, 0, 1, 1, 1)
    assert msg.active_uavs == ["uav_1"] and msg.dropped_uavs == ["uav_2"] and not msg.finished
    rows = {r.sensor_id: r for r in msg.sensors}
    assert rows[1].state == SensorState.COLLECTED and rows[1].uav_id == "uav_1" and rows[1].read_s == 12.5
    assert rows[3].state == SensorState.ABANDONED and rows[3].reason == "too far"
    assert itf.progress_msg(SensorLedger.from_sensor_ids([1]), [], [], True, Time()).plan_id == 0  # none yet: 0
    ledger.mark_collected("uav_1", [2], 14.0)  # a row made before (assigned) is not the one published now
    rows = {r.sensor_id: r for r in itf.progress_msg(ledger, ["uav_1"], {}, False, Time()).sensors}
    assert rows[2].state == SensorState.COLLECTED and rows[2].read_s == 14.0


def test_the_network_of_each_plan_shows_each_sensor_as_it_is_now() -> None:
    from dataclasses import replace

    from uav_fleet_planner.core.default_scenario import load_default_scenario

    sc = load_default_scenario()
    before = itf.network_msg(sc, [], Time())
    dead = [replace(s, alive=False) if s.id == sc.sensors[0].id else s for s in sc.sensors]
    after = itf.network_msg(sc, [], Time(), dead)
    assert before.sensors[0].alive and not after.sensors[0].alive
    assert [n.alive for n in after.sensors[1:]] == [n.alive for n in before.sensors[1:]]


def test_a_checked_status_for_the_monitor() -> None:
    msg = UavStatus(uav_id="uav_1", plan_id=2, state=UavStatus.COLLECTING, battery_s=400.0, current_waypoint=1,
                    sensors_collected=[4], sensors_missed=[5], missed_reasons=["hello refused"], detail="d")
    msg.header.stamp = Time(sec=3, nanosec=500_000_000)
    msg.pose.position.x, msg.pose.position.y = 10.0, 20.0
    status = itf.monitor_status(msg, StatusVerdict(problems=("pose: not finite",), capped="capped"))
    assert (status.uav_id, status.state, status.plan_id, status.t, status.x, status.y) == (
        "uav_1", VehicleState.COLLECTING, 2, 3.5, 10.0, 20.0)
    assert status.collected == (4,) and status.missed == ((5, "hello refused"),) and status.current_waypoint == 1
    assert status.problems == ("pose: not finite",) and status.capped == "capped" and status.detail == "d"


def test_network_changes_beside_the_known_sensors() -> None:
    msg = SensorNetwork(sensors=[SensorNode(id=1, alive=True), SensorNode(id=2, alive=False),
                                 SensorNode(id=9, position=Point(x=5.0, y=6.0), alive=False),
                                 SensorNode(id=10, buffer_fill=7.0)])
    added, died, problems = itf.network_changes(msg, {1, 2})
    assert [(s.id, s.x, s.y, s.alive) for s in added] == [(9, 5.0, 6.0, False)] and died == [2]
    assert len(problems) == 1 and problems[0].startswith("ignoring sensor 10: ") and "buffer_fill" in problems[0]


def test_a_plans_routes_and_abandoned_sensors() -> None:
    route = Route(uav_id="uav_1", waypoints=[RouteWaypoint(position=Point(x=1.0, y=2.0), arrival_s=10.0,
                                                           departure_s=40.0, sensor_ids=[3])])
    msg = FleetPlan(plan_id=4, routes=[route, Route(uav_id="uav_2")], abandoned_sensor_ids=[7],
                    abandoned_reasons=["too far"])
    assert route_legs(msg) == {"uav_1": [(1.0, 2.0, 30.0)], "uav_2": []}
    assert abandoned_of(msg) == {7: "too far"}
    msg.abandoned_reasons = []
    with pytest.raises(ValueError, match="abandoned ids and reasons differ in length"):
        abandoned_of(msg)


def test_an_uploads_hello_and_report() -> None:
    hello, data = itf.upload_msgs("uav_1", Upload(t=25.0, sensor_id=3, ok=True, data_bytes=2.0**40, upload_s=4.0), 12)
    assert (hello.uav_id, hello.sensor_id, hello.cp_id, hello.header.stamp.sec) == ("uav_1", 3, 12, 21)
    assert (data.sensor_id, data.ok, data.header.stamp.sec, data.upload_s) == (3, True, 25, 4.0)
    assert data.data_bytes == 2**32 - 1, "clamped to the field"
