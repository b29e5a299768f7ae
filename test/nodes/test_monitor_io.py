"""The coordinator's monitor beside its mission store and logger, without a ROS graph: what it
commits a restarted monitor carries on from; nothing changed, no transaction; notes throttled."""

from __future__ import annotations

from pathlib import Path

from uav_fleet_planner.core.mission import monitor as mon
from uav_fleet_planner.core.mission.ledger import SensorState
from uav_fleet_planner.core.plan import Plan
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.vehicle import VehicleState
from uav_fleet_planner.mission_store import MissionStore
from uav_fleet_planner.nodes.monitor_io import NoteLog, commit, open_monitor

TINY = load_scenario(str(Path(__file__).parents[1] / "core" / "fixtures" / "tiny.yaml"))  # uav_1, uav_2; sensors 1..7
ROUTES = {"uav_1": [(110.0, 105.0, 30.0)], "uav_2": [(890.0, 910.0, 30.0)]}
ASSIGNED = {"uav_1": [1, 2], "uav_2": [3, 4]}
ABANDONED = {5: "too far", 6: "too far", 7: "dead"}


class CountingStore(MissionStore):
    """A mission store that counts its outermost transactions (those that commit)."""

    transactions = 0

    def transaction(self):
        self.transactions += self._depth == 0  # a nested one joins the outer one
        return super().transaction()


def plan(plan_id: int) -> Plan:
    return Plan(plan_id=plan_id, scenario_name="tiny", mode="collaborative", algorithm="memetic", seed=3,
                settings={}, uavs=[], abandoned={})


def test_what_is_committed_a_restarted_monitor_carries_on_from(tmp_path: Path) -> None:
    store = CountingStore(tmp_path / "coordinator.sqlite")
    m = open_monitor(TINY, mon.MonitorSettings(startup_timeout_s=3.0), store, 0.0)
    assert m.ledger.plan_id == -1 and m.plan is None and not store.plans()
    commit(store, m, m.on_plan(plan(0), ASSIGNED, ABANDONED, ROUTES, 0.0), 1.0)
    read = m.on_read("uav_1", 1, 12.5, 300, 2.0)
    assert [type(a) for a in read if isinstance(a, mon.Upload)] == [mon.Upload]
    commit(store, m, read, 12.5)
    commit(store, m, m.on_status(mon.Status("uav_1", VehicleState.EN_ROUTE, 0, 13.0, 0.0, 0.0, 500.0, 0, (1,)), 3.5),
           13.0)
    drops = [a for a in m.tick(4.0) if isinstance(a, mon.DropUav)]
    assert [d.uav_id for d in drops] == ["uav_2"], "uav_1 reported; uav_2 never did"
    commit(store, m, drops, 20.0)
    assert store.transactions == 4
    rows = m.ledger.as_rows()
    store.close()

    again = MissionStore(tmp_path / "coordinator.sqlite")
    back = open_monitor(TINY, mon.MonitorSettings(), again, 100.0)
    assert back.ledger.as_rows() == rows and back.ledger.plan_id == 0 and back.plan.plan_id == 0
    assert back.ledger.get(1).state == SensorState.COLLECTED and back.route_sensors == ASSIGNED
    assert back.dropped == m.dropped and again.dropped()["uav_2"].t == 20.0
    assert [(u.sensor_id, u.uav_id, u.t, u.data_bytes) for u in again.uploads()] == [(1, "uav_1", 12.5, 300)]
    again.close()


def test_nothing_changed_opens_no_transaction(tmp_path: Path) -> None:
    store = CountingStore(tmp_path / "coordinator.sqlite")
    m = open_monitor(TINY, mon.MonitorSettings(), store, 0.0)
    commit(store, m, [], 0.0)  # a fresh monitor saves its starting values once
    before = store.transactions
    commit(store, m, [mon.Note("info", "nothing to store"), mon.CheckNow()], 0.0)
    assert store.transactions == before
    store.close()


class Lines:
    """A logger that keeps what it is given, by level."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, msg: str) -> None:
        self.lines.append(("info", msg))

    def warning(self, msg: str) -> None:
        self.lines.append(("warning", msg))

    def error(self, msg: str) -> None:
        self.lines.append(("error", msg))


def test_notes_are_logged_at_their_level_and_throttled_per_key() -> None:
    logger = Lines()
    notes = NoteLog(logger)
    for note in [mon.Note("info", "plan 0"), mon.Note("info", "plan 0"),  # not throttled: both
                 mon.Note("warning", "field left out: x", 3600.0, "field"),
                 mon.Note("warning", "field left out: y", 3600.0, "field"),  # same key: dropped
                 mon.Note("warning", "ignoring status: z", 3600.0, "refused"),
                 mon.Note("error", "re-plan call failed: gone", 3600.0),
                 mon.Note("error", "re-plan call failed: gone", 3600.0)]:  # keyed by its text: dropped
        notes.log(note)
    assert logger.lines == [("info", "plan 0"), ("info", "plan 0"), ("warning", "field left out: x"),
                            ("warning", "ignoring status: z"), ("error", "re-plan call failed: gone")]
