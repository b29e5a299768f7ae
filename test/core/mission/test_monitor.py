"""The mission monitor's rules, without a ROS graph: events in, actions out."""

from __future__ import annotations

from pathlib import Path

import pytest

from uav_fleet_planner.core.mission import monitor as mon
from uav_fleet_planner.core.mission.ledger import SensorState
from uav_fleet_planner.core.plan import Plan
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.vehicle import VehicleState as V

TINY = load_scenario(str(Path(__file__).parents[1] / "fixtures" / "tiny.yaml"))  # uav_1, uav_2; sensors 1..7
P, A, C, X = SensorState.PENDING, SensorState.ASSIGNED, SensorState.COLLECTED, SensorState.ABANDONED
#: uav_1 flies to sensors 1, 2 (one waypoint), uav_2 to 3, 4
ROUTES = {"uav_1": [(110.0, 105.0, 30.0)], "uav_2": [(890.0, 910.0, 30.0)]}
ASSIGNED = {"uav_1": [1, 2], "uav_2": [3, 4]}


def plan(plan_id: int) -> Plan:
    return Plan(plan_id=plan_id, scenario_name="tiny", mode="collaborative", algorithm="memetic", seed=3,
                settings={}, uavs=[], abandoned={})


def monitor(now: float = 0.0, **settings) -> mon.MissionMonitor:
    return mon.MissionMonitor(TINY, mon.MonitorSettings(**settings), now)


def planned(m: mon.MissionMonitor, plan_id: int = 0, now: float = 0.0, assigned=None, routes=None,
            abandoned=None) -> list[mon.Action]:
    return m.on_plan(plan(plan_id), ASSIGNED if assigned is None else assigned,
                     {5: "too far", 6: "too far", 7: "dead"} if abandoned is None else abandoned,
                     ROUTES if routes is None else routes, now)


def status(uav_id: str = "uav_1", state: V = V.EN_ROUTE, plan_id: int = 0, battery_s: float = 500.0, **kw):
    return mon.Status(uav_id, state, plan_id, kw.pop("t", 1.0), kw.pop("x", 0.0), kw.pop("y", 0.0), battery_s,
                      kw.pop("current_waypoint", 0), **kw)


def of(actions: list[mon.Action], kind: type) -> list:
    return [a for a in actions if isinstance(a, kind)]


def test_one_status_travels_in_and_its_actions_out() -> None:
    m = monitor()
    applied = planned(m)
    assert of(applied, mon.PlanApplied)[0].plan.plan_id == 0 and m.ledger.counts()["assigned"] == 4
    actions = m.on_status(status(collected=(1,), t=12.5), now=1.0)
    assert of(actions, mon.KeepStatus) == [mon.KeepStatus("uav_1")]
    assert of(actions, mon.Upload) == [mon.Upload(1, "uav_1", 12.5, int(TINY.sensor(1).data_bytes), 0.0, 0, False)]
    assert m.ledger.get(1).state == C and not m.replan_wanted
    saves = m.take_saves()
    assert saves["last_state"] == {"uav_1": int(V.EN_ROUTE)} and saves["plan_id"] == 0
    assert m.take_saves() == {}  # taken once


@pytest.mark.parametrize("events, reason", [
    ([("status", V.EN_ROUTE, 0.0)], "status silent for 4.0 s"),
    ([("status", V.FAILED, 0.0)], "reported FAILED: motor failure"),
    ([("status", V.LOST, 0.0)], "reported LOST: motor failure"),
    ([], "never reported in 4.0 s"),
    ([("refused", "uav id 'uav_9' on uav_1's topic", 1.0)],
     "every status refused for 4.0 s: uav id 'uav_9' on uav_1's topic"),
])
def test_drop_reasons(events, reason) -> None:
    """Silence, FAILED/LOST, never reporting and only refused statuses drop a UAV, once, with the reason."""
    m = monitor(status_timeout_s=3.0, startup_timeout_s=3.0)
    planned(m)
    for kind, what, at in events:
        if kind == "status":
            m.on_status(status(state=what, detail="motor failure"), now=at)
        else:
            m.refused("uav_1", what, at)
    m.on_status(status("uav_2"), now=3.9)
    actions = m.tick(4.0)
    assert of(actions, mon.DropUav) == [mon.DropUav("uav_1", reason, (1, 2))]
    assert m.dropped == {"uav_1": reason} and m.ledger.get(1).state == P and m.replan_wanted
    assert of(actions, mon.RequestReplan)[0].dropped == ("uav_1",)
    assert of(actions, mon.RequestReplan)[0].reporting == ("uav_2",)  # whose statuses go with the request
    assert of(m.tick(5.0), mon.DropUav) == []  # reported once


def test_a_failed_status_asks_for_the_check_at_once() -> None:
    m = monitor()
    planned(m)
    assert of(m.on_status(status(state=V.FAILED), now=0.5), mon.CheckNow) == [mon.CheckNow()]
    assert of(m.on_status(status(state=V.EN_ROUTE), now=0.6), mon.CheckNow) == []


@pytest.mark.parametrize("battery_s, state, plan_id, finished, replans", [
    (50.0, V.EN_ROUTE, 1, False, True),  # short of what the rest of the route needs: re-planned
    (5000.0, V.EN_ROUTE, 1, False, False),  # enough
    (50.0, V.IDLE, 1, False, False),  # not flying its route: no check
    (50.0, V.EN_ROUTE, 0, False, False),  # the status refers to an older plan's route
    (50.0, V.EN_ROUTE, 1, True, False),  # the mission is over
])
def test_short_battery_policy(battery_s, state, plan_id, finished, replans) -> None:
    """A UAV short of battery stays in and is re-planned once per plan."""
    m = monitor()
    planned(m, 0)
    planned(m, 1)
    m.finished = finished
    m.on_status(status(state=state, plan_id=plan_id, battery_s=battery_s, x=0.0, y=0.0), now=1.0)
    m.on_status(status("uav_2", plan_id=1), now=1.0)
    first, second = m.tick(1.5), m.tick(1.6)
    assert ("uav_1" in m.short_of_battery) == replans and m.replan_wanted == replans
    assert bool(of(first, mon.RequestReplan)) == replans
    assert not of(first + second, mon.DropUav) and "uav_1" not in m.dropped
    assert not [n for n in of(second, mon.Note) if "route it can fly" in n.text]  # once per plan


def test_route_need_counts_the_rest_of_the_route_less_the_margin() -> None:
    m = monitor(battery_margin_s=10.0)
    planned(m)
    u = TINY.uav("uav_1")
    s = status(x=110.0, y=105.0, current_waypoint=0, state=V.COLLECTING)
    dock = ((TINY.dock_x - 110.0) ** 2 + (TINY.dock_y - 105.0) ** 2) ** 0.5 / u.speed_mps
    assert m.route_need(s) == pytest.approx(dock + u.t0_s / 2 + u.reserve_s - 10.0)  # the hover under way not counted
    assert m.route_need(status(x=110.0, y=105.0, current_waypoint=1)) == pytest.approx(m.route_need(s))  # route done


@pytest.mark.parametrize("fallback, heard_at, wanted, failed_here, finished, due", [
    (True, None, True, False, False, True),  # never heard from, re-plan wanted
    (True, 4.0, True, False, False, True),  # silent for longer than planner_timeout_s
    (True, 9.0, True, False, False, False),  # heard from 1 s ago
    (True, None, False, False, False, False),  # nothing to re-plan
    (False, None, True, False, False, False),  # the fallback is off
    (True, None, True, True, False, False),  # it failed on this plan already
    (True, None, True, False, True, False),  # the mission is over
])
def test_fallback_due(fallback, heard_at, wanted, failed_here, finished, due) -> None:
    m = monitor(planner_timeout_s=5.0, fallback_replan=fallback)
    planned(m)
    if heard_at is not None:
        m.planner_heard(heard_at)
    m.replan_wanted, m.finished = wanted, finished
    if failed_here:
        m.fallback_failed("no UAV left")
    for u in ("uav_1", "uav_2"):
        m.on_status(status(u), now=9.5)
    actions = m.tick(10.0)
    assert bool(of(actions, mon.FallbackReplan)) == due
    if due:
        assert not of(actions, mon.RequestReplan)  # the local re-plan instead of asking
        (fallback,) = of(actions, mon.FallbackReplan)
        assert (fallback.previous.plan_id, fallback.out, fallback.collected) == (0, frozenset(), ())
        assert (fallback.margin_s, fallback.time_limit_s) == (60.0, 0.5)  # the settings' budget


def test_only_a_newer_plan_is_taken_and_a_status_names_only_the_ledgers_sensors() -> None:
    m = monitor()
    assert m.is_new(0) and set(m.known_sensors()) == set(range(1, 8))
    planned(m, 2)
    assert not m.is_new(2) and m.is_new(3)
    assert planned(m, 1) == [] and m.ledger.plan_id == 2


def test_a_fallback_plan_is_kept_and_numbered_on() -> None:
    m = monitor(planner_timeout_s=1.0)
    planned(m)
    m.replan_wanted = True
    (note,) = m.fallback_made(plan(1), 0.25)
    assert note.text.startswith("planner silent: fallback plan 1 by the coordinator in 0.250 s")
    assert m.fallback_plan_id == 1 and not m.replan_wanted
    planned(m, 1)
    assert m.ledger.plan_id == 1 and m.take_saves()["fallback_plan_id"] == 1
    assert m.health(5.0).message == "planner silent: fallback plan 1 by the coordinator"


def test_a_request_unanswered_or_lost_is_asked_again() -> None:
    m = monitor(planner_timeout_s=5.0, fallback_replan=False)
    planned(m)
    m.planner_heard(0.0)
    m.replan_wanted = True
    for u in ("uav_1", "uav_2"):
        m.on_status(status(u), now=0.5)
    (ask,) = of(m.tick(1.0), mon.RequestReplan)
    m.replan_sent(1.0)
    assert not of(m.tick(2.0), mon.RequestReplan)  # under way
    assert m.planner_heard(2.5) == []  # within REPLAN_LOST_S: the planner may be computing it
    lost = m.planner_heard(1.0 + mon.REPLAN_LOST_S + 0.5)
    assert of(lost, mon.CancelReplan) and m.replan_wanted and m.asked is None
    m.replan_sent(4.0)
    for u in ("uav_1", "uav_2"):
        m.on_status(status(u), now=9.5)
    unanswered = m.tick(9.5)
    assert of(unanswered, mon.CancelReplan) and of(unanswered, mon.RequestReplan)
    m.replan_sent(9.5)
    assert m.replan_answered("failed", "timed out", 10.0) == [mon.Note("error", "re-plan call failed: timed out")]
    assert m.replan_wanted and m.asked is None
    m.replan_sent(10.0)
    assert m.replan_answered("refused", "no plan", 10.5)[0].text == "planner refused the re-plan: no plan"
    assert not m.replan_wanted  # a refusal is not asked again
    m.replan_sent(11.0)
    assert m.replan_answered("planned", "plan 1", 11.5) == [mon.Note("info", "re-planned in 0.500 s: plan 1")]
    assert m.take_saves()["replan_wanted"] is False


@pytest.mark.parametrize("reader, sensor, dropped, replans", [
    ("uav_1", 1, False, False),  # its own
    ("uav_1", 3, False, True),  # another live UAV's: that one need not fly there
    ("uav_2", 3, True, False),  # a dropped UAV reads one of its released sensors: on no live route
    ("uav_2", 1, True, True),  # ... one on a live UAV's route
    ("uav_2", 1, False, True),
])
def test_read_by_another(reader, sensor, dropped, replans) -> None:
    m = monitor()
    planned(m)
    if dropped:  # uav_2 is dropped and its sensors re-planned to uav_1 (which did not read them)
        m.dropped["uav_2"] = "status silent"
        m.ledger.release_uav("uav_2", "status silent")
    m.on_status(status(reader, collected=(sensor,)), now=1.0)
    assert m.ledger.get(sensor).state == C and m.ledger.get(sensor).uav_id == reader
    assert m.replan_wanted == replans


def test_a_dropped_uav_reading_a_sensor_on_a_live_route_re_plans() -> None:
    m = monitor()
    planned(m)
    m.dropped["uav_2"] = "status silent"
    m.ledger.release_uav("uav_2", "status silent")
    planned(m, 1, assigned={"uav_1": [1, 2, 3, 4], "uav_2": []}, routes={**ROUTES, "uav_2": []})
    assert not m.replan_wanted
    actions = m.on_read("uav_2", 3, 20.0, 5000, 2.5)
    assert of(actions, mon.Upload) == [mon.Upload(3, "uav_2", 20.0, 5000, 2.5, -1, True)]  # read unassigned
    assert m.replan_wanted and m.ledger.get(3).data_bytes == 5000


@pytest.mark.parametrize("ok, reported_by, counts", [
    (True, "uav_1", True),
    (True, None, True),  # a report that names no UAV: the topic's
    (False, "uav_1", False),  # a failed read: the statuses' missed list brings it back
    (True, "uav_2", False),  # another UAV's report on uav_1's topic
])
def test_only_a_successful_read_reported_by_the_topics_uav_counts(ok, reported_by, counts) -> None:
    m = monitor()
    planned(m)
    actions = m.on_read("uav_1", 1, 20.0, 700, 2.0, ok, reported_by)
    assert bool(of(actions, mon.Upload)) is counts and (m.ledger.get(1).state == C) is counts


def test_a_plan_holding_sensors_already_read_by_another_re_plans() -> None:
    m = monitor()
    planned(m)
    m.on_status(status("uav_2", collected=(3,)), now=1.0)
    m.replan_wanted = False
    planned(m, 1, assigned={"uav_1": [1, 2, 3], "uav_2": [4]})
    assert m.replan_wanted  # the plan was made before sensor 3 was read


def test_failed_reads_are_counted_in_the_ledger_and_re_planned_until_given_up() -> None:
    m = monitor()
    planned(m)
    m.on_status(status(missed=((1, "hello refused"),)), now=1.0)
    assert m.ledger.get(1).state == P and m.ledger.get(1).misses == 1 and m.replan_wanted
    m.replan_wanted = False
    planned(m, 1)
    m.on_status(status(plan_id=1, missed=((1, "hello refused"),)), now=2.0)
    record = m.ledger.get(1)
    assert (record.state, record.misses) == (X, 2) and record.reason.startswith("not read: missed 2 times")
    assert not m.replan_wanted  # given up on: nothing to re-plan
    m.on_status(status(plan_id=0, missed=((2, "an older plan's"),)), now=3.0)
    assert m.ledger.get(2).misses == 0  # a miss on an older plan's route is not counted
    m.on_status(status(plan_id=1, missed=((2, "no answer"),)), now=3.0)
    assert m.ledger.get(2).misses == 1 and m.replan_wanted


@pytest.mark.parametrize("states, wanted, heard, over", [
    ({"uav_1": V.LANDED, "uav_2": V.LANDED}, False, True, True),
    ({"uav_1": V.LANDED, "uav_2": V.EN_ROUTE}, False, True, False),
    ({"uav_1": V.LANDED, "uav_2": V.FAILED}, False, True, True),
    ({"uav_1": V.LANDED, "uav_2": V.LANDED}, True, True, False),  # a re-plan is wanted and the planner is up
    ({"uav_1": V.LANDED, "uav_2": V.LANDED}, True, False, True),  # ... the planner silent: ends without
    ({"uav_1": V.LANDED, "uav_2": V.IDLE}, False, True, False),  # on the ground with a route to fly
])
def test_mission_finished(states, wanted, heard, over) -> None:
    m = monitor(planner_timeout_s=5.0)
    planned(m)
    for u, s in states.items():
        m.on_status(status(u, state=s, collected=(1,) if u == "uav_1" else ()), now=9.0)
    m.on_read("uav_1", 1, 1.0, 700, 2.0)
    if heard:
        m.planner_heard(9.0)
    m.replan_wanted = wanted
    actions = m.finish_if_over(10.0)
    assert bool(of(actions, mon.MissionFinished)) == over == m.finished
    if over:
        assert {r.state for r in m.ledger.as_rows()} <= {C, X}
        assert of(actions, mon.MissionFinished)[0].abandoned == (2, 3, 4)
        silent_end = m.ledger.get(2).reason.startswith("mission ended; planner silent, no re-plan")
        assert silent_end == (wanted and not heard)


@pytest.mark.parametrize("report", [True, False])
def test_the_mission_waits_for_the_upload_report_of_a_read_a_status_gave(report) -> None:
    """A landed UAV's status says it read sensor 1; the mission ends once its upload report (the
    read's own time and bytes) is in, or ``status_timeout_s`` after the status without one."""
    m = monitor(status_timeout_s=3.0)
    planned(m)
    m.planner_heard(9.0)
    for u in ("uav_1", "uav_2"):
        m.on_status(status(u, state=V.LANDED, collected=(1,) if u == "uav_1" else (), t=5.0), now=9.0)
    assert not of(m.finish_if_over(10.0), mon.MissionFinished) and m.ledger.get(1).data_bytes == -1
    if report:
        m.on_read("uav_1", 1, 4.5, 700, 2.0)
        actions = m.finish_if_over(10.5)
        assert of(actions, mon.MissionFinished) and (m.ledger.get(1).time, m.ledger.get(1).data_bytes) == (4.5, 700)
        assert not [n for n in of(actions, mon.Note) if n.level == "warning"]
    else:
        m.planner_heard(12.0)
        assert not of(m.finish_if_over(12.0), mon.MissionFinished)
        actions = m.finish_if_over(12.1)
        assert of(actions, mon.MissionFinished) and m.ledger.get(1).state == C
        assert any("no upload report of sensors [1]" in n.text for n in of(actions, mon.Note))


@pytest.mark.parametrize("routes, rolls", [(ROUTES, True), ({"uav_1": [], "uav_2": []}, False)])
def test_sortie_rollover(routes, rolls) -> None:
    """After the mission ends, a plan with a route to fly starts a fresh ledger; the finished one is saved."""
    m = monitor()
    planned(m)
    for u in ("uav_1", "uav_2"):
        m.on_status(status(u, state=V.LANDED, collected=(1, 2) if u == "uav_1" else ()), now=1.0)
    for sid in (1, 2):
        m.on_read("uav_1", sid, 1.0, 700, 2.0)
    m.planner_heard(1.0)
    assert of(m.finish_if_over(1.0), mon.MissionFinished)
    m.take_saves()
    planned(m, 5, routes=routes, assigned={u: ids if routes[u] else [] for u, ids in ASSIGNED.items()})
    saves = m.take_saves()
    assert ("sortie_ledger_0" in saves) == rolls and m.finished != rolls
    if rolls:
        assert [1, int(C), "uav_1", ""] in saves["sortie_ledger_0"]
        assert m.sortie_plan_id == 5 and saves["sortie_plan_id"] == 5 and m.last_state == {}
        assert m.ledger.get(1).state == A  # a fresh ledger
        # a status of the former sortie counts not for a UAV that has a route in this one
        assert m.on_status(status("uav_1", plan_id=0, collected=(1,)), now=2.0) == []
        assert m.ledger.get(1).state == A


def test_a_restarted_monitor_carries_on_from_what_was_saved() -> None:
    m = monitor()
    records = {}
    saved: dict = {}

    def commit() -> None:
        records.update({r.sensor_id: r for r in m.ledger.take_changes()})
        saved.update(m.take_saves())

    planned(m)
    m.on_status(status(collected=(1,), missed=((2, "hello refused"),)), now=1.0)
    m.on_status(status("uav_2", state=V.LANDED), now=1.0)
    commit()
    plan_now = m.plan
    reborn = mon.MissionMonitor(TINY, mon.MonitorSettings(), 50.0, saved={k: saved[k] for k in mon.SAVED_KEYS
                                                                           if k in saved},
                                records=list(records.values()), dropped={"uav_9": "gone"}, plan=plan_now)
    assert reborn.ledger.plan_id == 0 and reborn.ledger.get(1).state == C and reborn.ledger.get(2).misses == 1
    assert reborn.replan_wanted and reborn.route_sensors == ASSIGNED and reborn.routes == ROUTES
    assert reborn.last_state["uav_2"] == int(V.LANDED) and reborn.dropped == {"uav_9": "gone"}
    # the start-up timeout counts from the restart; a UAV that had landed need not report again
    assert of(reborn.tick(50.0 + 19.0), mon.DropUav) == []
    assert of(reborn.tick(50.0 + 21.0), mon.DropUav) == [mon.DropUav("uav_1", "never reported in 21.0 s", ())]


@pytest.mark.parametrize("name, value", [("status_timeout_s", 0.0), ("battery_margin_s", -1.0),
                                         ("fallback_time_limit_s", 0.0), ("replan_margin_s", 3601.0)])
def test_settings_are_checked_against_their_ranges(name, value) -> None:
    with pytest.raises(ValueError, match=rf"^{name}: must be in \["):
        mon.MonitorSettings(**{name: value})


def test_settings_are_checked() -> None:
    m = monitor()
    m.configure(status_timeout_s=7.0)
    assert m.detector.status_timeout_s == 7.0


def test_clock_and_link_health() -> None:
    m = monitor(clock_timeout_s=2.0, status_timeout_s=3.0)
    planned(m)
    m.planner_heard(0.0)
    m.clock(5_000_000_000, 0.0)
    m.clock(5_000_000_000, 2.5)
    assert m.clock_problem(2.5) == "/clock stopped at 5.0 s for 2.5 s"
    m.clock(6_000_000_000, 2.6)
    assert m.clock_problem(2.7) == ""
    told = m.on_status(status(capped="battery above the endurance", problems=("pose",)), now=1.0)
    assert mon.Note("warning", "battery above the endurance") in told
    assert mon.Note("warning", "field left out: pose", 2.0, "field") in told
    assert mon.Note("warning", "battery above the endurance") not in m.on_status(
        status(capped="battery above the endurance", problems=("pose",)), now=1.0)  # told once per UAV
    health = m.health(2.7)
    links = {link.uav_id: link for link in health.links}
    assert links["uav_1"].level == "warn" and links["uav_1"].message.endswith("pose; battery above the endurance")
    assert links["uav_2"].message.startswith("no status yet")
    assert health.level == "ok" and health.counts["assigned"] == 4


def test_health_problems_are_told_when_they_start() -> None:
    m = monitor(planner_timeout_s=5.0)
    planned(m)
    m.planner_heard(0.0)
    assert m.health(1.0).note is None and m.health(1.0).level == "ok"
    silent = m.health(7.0)
    assert (silent.level, silent.note) == ("warn", mon.Note("warning", "planner silent for 7.0 s"))
    assert m.health(8.0).note is None  # still the same level: told once
    m.replan_wanted = True
    assert m.health(9.0).note == mon.Note("error", "planner silent for 9.0 s")


def test_progress_goes_out_at_once_for_a_plan_a_drop_or_the_end_and_reads_at_most_once_a_period() -> None:
    """The coordinator publishes the whole ledger: when something it shows changed, a new plan, a
    drop-out or the end at once, reads at most every PROGRESS_PERIOD_S, nothing new not at all."""
    period = mon.PROGRESS_PERIOD_S
    m = monitor(status_timeout_s=3.0)
    assert m.progress_due(0.0)  # the first one
    m.progress_published(0.0)
    assert not m.progress_due(0.1)  # nothing changed
    planned(m, now=0.2)
    assert m.progress_due(0.2)  # a new plan: at once
    m.progress_published(0.2)
    m.on_status(status(collected=(1,)), now=0.3)
    assert not m.progress_due(0.3) and not m.progress_due(0.2 + 0.99 * period)  # a read waits for the period
    assert m.progress_due(0.2 + period)
    m.progress_published(0.2 + period)
    assert not m.progress_due(5.0)
    m.on_status(status("uav_2"), now=5.0)
    m.tick(5.0)  # uav_1 silent for 4.7 s: dropped
    assert "uav_1" in m.dropped and m.progress_due(5.0)  # a drop-out: at once
    m.progress_published(5.0)
    m.finished = True
    assert m.progress_due(5.1)  # the end: at once
