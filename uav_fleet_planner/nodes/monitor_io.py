"""The coordinator's :class:`~..core.mission.monitor.MissionMonitor` beside its node's mission
store and logger: restored from the store, its changes committed to it, its notes logged.

ROS-free but for the logger (a node's, or anything with ``info``, ``warning`` and ``error``).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from typing import Protocol, Sequence

from ..core.mission.monitor import (
    SAVED_KEYS, Action, DropUav, MissionMonitor, MonitorSettings, Note, PlanApplied, Upload)
from ..core.plan import plan_from_json, plan_to_json
from ..core.scenario import Scenario
from ..mission_store import MissionStore, UploadRecord


def open_monitor(scenario: Scenario, settings: MonitorSettings, store: MissionStore, now: float) -> MissionMonitor:
    """The monitor of ``scenario`` carrying on from what an earlier run left in ``store`` (its
    saved values, ledger records, dropped UAVs and latest plan; nothing: a fresh mission)."""
    plans = store.plans()
    return MissionMonitor(
        scenario, settings, now, saved={k: v for k in SAVED_KEYS if (v := store.get(k)) is not None},
        records=store.records(), dropped={u: d.reason for u, d in store.dropped().items()},
        plan=plan_from_json(plans[-1][1]) if plans else None)


def commit(store: MissionStore, monitor: MissionMonitor, actions: Sequence[Action], now_s: float) -> None:
    """Commit what ``actions`` and the monitor changed — the ledger's records, the saved values,
    uploads, drops (at mission time ``now_s``) and plans — in one transaction (none if nothing did)."""
    records, saves = monitor.ledger.take_changes(), monitor.take_saves()
    stored = [a for a in actions if isinstance(a, (Upload, DropUav, PlanApplied))]
    with store.transaction() if records or saves or stored else nullcontext():
        store.save_records(records)
        for key, value in saves.items():
            store.put(key, value)
        for a in stored:
            match a:
                case Upload():
                    store.add_upload(UploadRecord(a.sensor_id, a.uav_id, a.t, a.data_bytes, a.upload_s, a.plan_id),
                                     replace=a.measured)
                case DropUav():
                    store.drop_uav(a.uav_id, a.reason, now_s)
                case PlanApplied():
                    store.save_plan(a.plan.plan_id, plan_to_json(a.plan, indent=None))


class Logger(Protocol):
    """A node's logger, as far as notes use it."""

    def info(self, msg: str) -> None: ...

    def warning(self, msg: str) -> None: ...

    def error(self, msg: str) -> None: ...


class NoteLog:
    """Logs the monitor's :class:`~..core.mission.monitor.Note` lines at their level, a throttled
    one at most once per its ``throttle_s`` of wall time per key (rclpy's throttle is per line of
    code, and every note is logged from this one)."""

    def __init__(self, logger: Logger) -> None:
        self.logger = logger
        self._told: dict[str, float] = {}  # throttle key -> wall time it was last logged

    def log(self, note: Note) -> None:
        now = time.monotonic()
        key = note.key or note.text
        if note.throttle_s and now - self._told.get(key, -note.throttle_s) < note.throttle_s:
            return
        self._told[key] = now
        if note.level == "error":
            self.logger.error(note.text)
        elif note.level == "warning":
            self.logger.warning(note.text)
        else:
            self.logger.info(note.text)
