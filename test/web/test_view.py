"""FleetView: the page's state from real fleet messages (no ROS graph needed)."""

from __future__ import annotations

from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Log

from uav_fleet_msgs.msg import FleetPlan, MissionProgress, Route, RouteWaypoint, SensorState, UavStatus
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.web.view import TRACK_STEP_M, FleetView, flatten

SCENARIO = Path(__file__).resolve().parents[1] / "nodes" / "fixtures" / "mission_scenario.yaml"


def _view() -> FleetView:
    return FleetView(load_scenario(SCENARIO))


def _plan(plan_id: int, routes: dict[str, list[int]], abandoned: dict[int, str] | None = None) -> FleetPlan:
    msg = FleetPlan(plan_id=plan_id, collected_priority=100.0)
    for uav_id, sensors in routes.items():
        r = Route(uav_id=uav_id, plan_id=plan_id, waypoints=[RouteWaypoint(cp_id=i, sensor_ids=[s])
                                                            for i, s in enumerate(sensors)])
        r.start.x, r.dock.x = 100.0, 1000.0
        msg.routes.append(r)
    msg.abandoned_sensor_ids = list((abandoned or {}).keys())
    msg.abandoned_reasons = list((abandoned or {}).values())
    return msg


def _status(uav_id: str, state: int, x: float, y: float, detail: str = "") -> UavStatus:
    msg = UavStatus(uav_id=uav_id, state=state, battery_pct=80.0, detail=detail, current_waypoint=0)
    msg.pose.position.x, msg.pose.position.y = x, y
    return msg


def _progress(rows: dict[int, tuple[int, str, str]], dropped: list[str] = (), finished: bool = False):
    sensors = [SensorState(sensor_id=i, state=s, uav_id=u, reason=r) for i, (s, u, r) in rows.items()]
    count = {k: sum(1 for s, _, _ in rows.values() if s == v) for k, v in
             (("pending", 0), ("assigned", 1), ("collected", 2), ("abandoned", 3))}
    return MissionProgress(total=len(rows), sensors=sensors, dropped_uavs=list(dropped), finished=finished, **count)


def test_snapshot_starts_from_the_scenario_map() -> None:
    snap = _view().snapshot()
    assert snap["type"] == "snapshot" and snap["map"]["x_max"] == 2000 and snap["map"]["dock"] == [1000, 1000]
    assert snap["map"]["starts"]["uav_2"] == [1900, 100] and len(snap["sensors"]) == 30
    assert all(s["s"] == "pending" for s in snap["sensors"]) and snap["progress"]["plan_id"] is None


def test_plan_progress_and_a_dropout_become_sensor_states_events_and_a_replan_latency() -> None:
    view = _view()
    view.on_plan(_plan(0, {"uav_1": [1, 2], "uav_2": [11]}, {30: "not enough battery"}), wall=100.0)
    d = view.delta()
    states = {s["id"]: (s["s"], s["u"], s["r"]) for s in d["sensors"]}
    assert states[1] == ("assigned", "uav_1", "") and states[11] == ("assigned", "uav_2", "")
    assert states[30] == ("abandoned", "", "not enough battery")
    assert d["routes"]["uav_1"]["pts"][0] == [100.0, 0.0] and d["events"][0]["kind"] == "plan"
    assert view.delta() is None, "nothing changed since the last delta"

    view.on_status(_status("uav_2", UavStatus.FAILED, 1500, 300, "simulated failure"), wall=101.0)
    view.on_progress(_progress({1: (2, "uav_1", ""), 2: (1, "uav_1", ""), 11: (0, "", ""),
                                30: (3, "", "not enough battery")}, dropped=["uav_2"]), wall=101.5)
    d = view.delta()
    assert [s["id"] for s in d["sensors"]] == [1, 11], "only the sensors whose state changed"
    texts = [e["text"] for e in d["events"]]
    assert texts[0] == "uav_2 FAILED: simulated failure"
    assert texts[1].startswith("uav_2 dropped out: FAILED (simulated failure)")
    assert d["progress"]["collected"] == 1 and d["progress"]["collected_priority"] == 58.0

    view.on_plan(_plan(1, {"uav_1": [2, 11], "uav_2": []}), wall=101.8)
    d = view.delta()
    assert d["progress"]["plan_id"] == 1 and abs(d["progress"]["replan_latency_s"] - 0.8) < 1e-9
    assert "re-plan -> plan 1" in d["events"][0]["text"] and d["routes"]["uav_2"]["pts"] == []
    view.on_plan(_plan(1, {"uav_1": [2, 11]}), wall=120.0)  # re-delivered after a planner restart
    assert view.delta() is None
    snap = view.snapshot()
    assert snap["seq"] == view.seq and len(snap["events"]) == 4
    assert {s["id"]: s["s"] for s in snap["sensors"]}[1] == "collected", "a later plan does not undo a collection"


def test_flown_track_grows_by_steps_and_battery_comes_from_its_topic() -> None:
    view = _view()
    for x in (100.0, 101.0, 100.0 + TRACK_STEP_M, 100.0 + 3 * TRACK_STEP_M):
        view.on_status(_status("uav_1", UavStatus.EN_ROUTE, x, 100.0))
    view.on_battery("uav_1", 0.423)
    d = view.delta()
    assert d["tracks"] == {"uav_1": [[100.0, 100.0], [105.0, 100.0], [115.0, 100.0]]}
    assert d["uavs"]["uav_1"]["battery"] == 42.3 and d["uavs"]["uav_1"]["state"] == "EN_ROUTE"
    view.on_status(_status("uav_1", 42, 0.0, 0.0))  # unknown state: ignored
    view.on_status(_status("uav_1", UavStatus.EN_ROUTE, float("nan"), 0.0))
    assert view.delta() is None


def test_warnings_from_diagnostics_and_logs_are_events_once_per_change() -> None:
    view = _view()
    diag = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.OK, name="planner", message="ok"),
                                   DiagnosticStatus(level=DiagnosticStatus.WARN, name="uav_1", message="link weak")])
    view.on_diagnostics(diag, wall=10.0)
    diag.status[1].message = "link weak (3 s)"  # the same level again: no new event
    view.on_diagnostics(diag, wall=11.0)
    view.on_log(Log(level=Log.INFO, name="coordinator", msg="plan 0"), wall=12.0)
    view.on_log(Log(level=Log.ERROR, name="coordinator", msg="planner refused the re-plan: unknown UAV uav_9"),
                wall=12.0)
    events = view.delta()["events"]
    assert [(e["level"], e["text"]) for e in events] == [
        ("warn", "uav_1: link weak"), ("error", "coordinator: planner refused the re-plan: unknown UAV uav_9")]
    diag.status[1].level = DiagnosticStatus.OK
    view.on_diagnostics(diag, wall=12.0)
    diag.status[1].level = DiagnosticStatus.ERROR
    diag.status[1].message = "link lost"
    view.on_diagnostics(diag, wall=13.0)
    assert [e["text"] for e in view.delta()["events"]] == ["uav_1: link lost"], "back to OK, then ERROR: an event"


def test_campaign_messages_flatten_to_printable_fields() -> None:
    status = _status("uav_1", UavStatus.COLLECTING, 1.5, 2.0)
    status.sensors_collected = list(range(25))
    fields = flatten((n, getattr(status, n)) for n in status.get_fields_and_field_types())
    assert fields["uav_id"] == "uav_1" and fields["pose.position.x"] == 1.5 and fields["state"] == 3
    assert fields["sensors_collected"].endswith("19 (+5)")
    view = _view()
    view.on_campaign(fields)
    assert view.delta()["campaign"] == fields


def test_uav_colours_are_the_figures_and_every_event_is_in_mission_time() -> None:
    from uav_fleet_planner.core.plotting import colours

    scenario = load_scenario(SCENARIO)
    view = FleetView(scenario)
    assert view.snapshot()["map"]["colours"] == colours(scenario)
    view.on_log(Log(level=Log.WARN, name="planner", msg="before any mission time"), wall=5.0)
    status = _status("uav_1", UavStatus.EN_ROUTE, 10.0, 10.0)
    status.header.stamp.sec = 368
    view.on_status(status, wall=20.0)
    view.on_log(Log(level=Log.ERROR, name="coordinator", msg="refused"), wall=21.0)
    diag = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="uav_1", message="weak")])
    diag.header.stamp.sec = 1_700_000_000  # a node on the wall clock: not mission time
    view.on_diagnostics(diag, wall=22.0)
    events = view.delta()["events"]
    assert [(e["t"], e["wall"]) for e in events] == [(0.0, 5.0), (368.0, 21.0), (368.0, 22.0)]


def test_a_fleet_on_the_wall_clock_is_shown_in_mission_time_from_its_first_stamp() -> None:
    view = FleetView(load_scenario(SCENARIO), wall_stamps=True)
    plan = _plan(0, {"uav_1": [1]})
    plan.header.stamp.sec = 1_798_000_000
    view.on_plan(plan, wall=1.0)
    status = _status("uav_1", UavStatus.EN_ROUTE, 10.0, 10.0, detail="")
    status.header.stamp.sec, status.header.stamp.nanosec = 1_798_000_125, 500_000_000
    view.on_status(status, wall=2.0)
    view.on_log(Log(level=Log.WARN, name="coordinator", msg="late"), wall=3.0)
    assert [e["t"] for e in view.delta()["events"]] == [0.0, 125.5]
    assert view.mission_t == 125.5


def test_the_page_takes_each_uavs_colour_from_the_map_and_shows_mission_time() -> None:
    app = (Path(__file__).resolve().parents[2] / "uav_fleet_planner" / "web" / "static" / "app.js").read_text()
    assert "state.map.colours[uavId]" in app and "PALETTE" not in app
    assert "t.textContent = fmtTime(e.t);" in app and "t.title = fmtWall(e.wall);" in app
