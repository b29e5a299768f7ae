"""The SQLite mission store: key/value state, plans, the sensor ledger, uploads, dropped UAVs.

Every write is committed (WAL, ``synchronous=NORMAL``: it survives the process being killed)
before the call returns; :meth:`MissionStore.transaction` groups several writes into one
commit. Values of :meth:`MissionStore.put` are JSON.
"""

from __future__ import annotations

import json
import os
import re
import sqlite3
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from ..core.mission.ledger import SensorRecord, SensorState

#: Environment variable that overrides the default state directory (the tests set it).
STATE_DIR_ENV = "UAV_FLEET_STATE_DIR"
#: Mission id used when none is given.
DEFAULT_MISSION_ID = "default"
_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS kv (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS plans (plan_id INTEGER PRIMARY KEY, plan TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sensors (
    sensor_id INTEGER PRIMARY KEY, state INTEGER NOT NULL, uav_id TEXT NOT NULL, plan_id INTEGER NOT NULL,
    time REAL NOT NULL, reason TEXT NOT NULL, note TEXT NOT NULL, misses INTEGER NOT NULL DEFAULT 0,
    data_bytes REAL NOT NULL DEFAULT -1);
CREATE TABLE IF NOT EXISTS uploads (
    sensor_id INTEGER NOT NULL, uav_id TEXT NOT NULL, t REAL NOT NULL, data_bytes INTEGER NOT NULL,
    upload_s REAL NOT NULL, plan_id INTEGER NOT NULL, UNIQUE (sensor_id, uav_id));
CREATE TABLE IF NOT EXISTS dropped (uav_id TEXT PRIMARY KEY, reason TEXT NOT NULL, t REAL NOT NULL);
"""


class StoreError(ValueError):
    """The store cannot be opened or used; the message names the file or the setting."""


@dataclass(frozen=True)
class UploadRecord:
    """One sensor's data read by a UAV: who, when (mission s), how many bytes, under which plan."""

    sensor_id: int
    uav_id: str
    t: float
    data_bytes: int
    upload_s: float = 0.0
    plan_id: int = -1


@dataclass(frozen=True)
class DroppedUav:
    """A UAV the coordinator dropped, why and when (mission s)."""

    uav_id: str
    reason: str
    t: float


def state_dir(configured: str = "") -> Path:
    """The state directory: ``configured`` when set, else ``$UAV_FLEET_STATE_DIR``, else
    ``$ROS_HOME/uav_fleet``, else ``~/.ros/uav_fleet``."""
    if configured:
        return Path(configured).expanduser()
    if os.environ.get(STATE_DIR_ENV):
        return Path(os.environ[STATE_DIR_ENV]).expanduser()
    ros_home = os.environ.get("ROS_HOME")
    return (Path(ros_home).expanduser() if ros_home else Path.home() / ".ros") / "uav_fleet"


def store_path(mission_id: str, node_name: str, directory: str = "") -> Path:
    """``<state_dir>/<mission_id>/<node>.sqlite``; ``node_name`` may be a fully qualified ROS
    name (``/uav_1/uav_proxy`` -> ``uav_1.uav_proxy.sqlite``). Raises StoreError on an id that
    is not a plain file name."""
    if not _SAFE_NAME.match(mission_id or ""):
        raise StoreError(f"parameter mission_id: {mission_id!r} is not a plain name (letters, digits, _ . -)")
    node = ".".join(part for part in node_name.split("/") if part)
    if not _SAFE_NAME.match(node):
        raise StoreError(f"node name {node_name!r} cannot name a state file")
    return state_dir(directory) / mission_id / f"{node}.sqlite"


def _delete(path: Path) -> None:
    for suffix in ("", "-wal", "-shm"):
        Path(f"{path}{suffix}").unlink(missing_ok=True)


def forget(mission_id: str, node_name: str, directory: str = "") -> None:
    """Delete what node ``node_name`` saved of mission ``mission_id`` (what ``new=True`` does when it
    opens), so that a node opening it later, and any restart of it, begins the mission afresh."""
    path = store_path(mission_id, node_name, directory)
    try:
        _delete(path)
    except OSError as e:
        raise StoreError(f"state file {path}: {e}") from None


class MissionStore:
    """One node's state for one mission, in the SQLite file ``path``.

    ``new=True`` deletes what an earlier run left there first. :attr:`resumed` tells whether
    the file held state of an earlier run.
    """

    def __init__(self, path: Path | str, new: bool = False) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if new:
                _delete(self.path)
            self._db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(_SCHEMA)
            columns = {row[1] for row in self._db.execute("PRAGMA table_info(sensors)")}
            if "misses" not in columns:  # an older file
                self._db.execute("ALTER TABLE sensors ADD COLUMN misses INTEGER NOT NULL DEFAULT 0")
            if "data_bytes" not in columns:
                self._db.execute("ALTER TABLE sensors ADD COLUMN data_bytes REAL NOT NULL DEFAULT -1")
            self.resumed = self._db.execute("SELECT 1 FROM kv WHERE key = 'created'").fetchone() is not None
            if not self.resumed:
                self._db.execute("INSERT INTO kv VALUES ('created', 'true')")
        except (OSError, sqlite3.Error) as e:
            raise StoreError(f"state file {self.path}: {e}") from None
        self._lock = threading.RLock()
        self._depth = 0

    @classmethod
    def open(cls, mission_id: str, node_name: str, directory: str = "", new: bool = False) -> MissionStore:
        """The store of node ``node_name`` in mission ``mission_id`` (see :func:`store_path`)."""
        return cls(store_path(mission_id, node_name, directory), new=new)

    @contextmanager
    def transaction(self) -> Iterator[None]:
        """Group the writes inside into one commit (nested calls join the outer one)."""
        with self._lock:
            if self._depth == 0:
                self._db.execute("BEGIN IMMEDIATE")
            self._depth += 1
            try:
                yield
            except BaseException:
                self._depth -= 1
                if self._depth == 0:
                    self._db.execute("ROLLBACK")
                raise
            self._depth -= 1
            if self._depth == 0:
                self._db.execute("COMMIT")

    def close(self) -> None:
        """Close the database (everything is already committed)."""
        with self._lock:
            self._db.close()

    # -- key/value ------------------------------------------------------------------------
    def get(self, key: str, default: Any = None) -> Any:
        """The JSON value stored under ``key``, or ``default``."""
        row = self._db.execute("SELECT value FROM kv WHERE key = ?", (key,)).fetchone()
        return json.loads(row[0]) if row else default

    def put(self, key: str, value: Any) -> None:
        """Store ``value`` (JSON-serialisable) under ``key``."""
        text = json.dumps(value, allow_nan=False, separators=(",", ":"))
        with self.transaction():
            self._db.execute("INSERT OR REPLACE INTO kv VALUES (?, ?)", (key, text))

    # -- plans ----------------------------------------------------------------------------
    def save_plan(self, plan_id: int, plan_json: str) -> None:
        """Keep a plan (its JSON) under its id."""
        with self.transaction():
            self._db.execute("INSERT OR REPLACE INTO plans VALUES (?, ?)", (int(plan_id), plan_json))

    def plans(self) -> list[tuple[int, str]]:
        """Every plan kept, as (plan id, JSON), oldest first."""
        return [(int(i), p) for i, p in self._db.execute("SELECT plan_id, plan FROM plans ORDER BY plan_id")]

    def next_plan_id(self) -> int:
        """One more than the highest plan id kept (0 when none)."""
        row = self._db.execute("SELECT MAX(plan_id) FROM plans").fetchone()
        return 0 if row[0] is None else int(row[0]) + 1

    # -- the sensor ledger ----------------------------------------------------------------
    def save_records(self, records: Iterable[SensorRecord]) -> None:
        """Write ledger records (replacing the earlier record of each sensor)."""
        rows = [(r.sensor_id, int(r.state), r.uav_id, r.plan_id, r.time, r.reason, r.note, r.misses, r.data_bytes)
                for r in records]
        if rows:
            with self.transaction():
                self._db.executemany("INSERT OR REPLACE INTO sensors (sensor_id, state, uav_id, plan_id, time, reason, "
                                     "note, misses, data_bytes) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)

    def records(self) -> list[SensorRecord]:
        """Every ledger record kept, by sensor id."""
        return [SensorRecord(int(sid), SensorState(state), uav, int(plan), float(t), reason, note, int(misses),
                             float(data_bytes))
                for sid, state, uav, plan, t, reason, note, misses, data_bytes in
                self._db.execute("SELECT sensor_id, state, uav_id, plan_id, time, reason, note, misses, data_bytes "
                                 "FROM sensors ORDER BY sensor_id")]

    # -- uploads --------------------------------------------------------------------------
    def add_upload(self, upload: UploadRecord, replace: bool = False) -> bool:
        """Record an upload; when this UAV's read of the sensor is known already, False and
        nothing written unless ``replace`` (a measured report replacing an estimate)."""
        with self.transaction():
            cur = self._db.execute(
                f"INSERT OR {'REPLACE' if replace else 'IGNORE'} INTO uploads VALUES (?, ?, ?, ?, ?, ?)",
                (int(upload.sensor_id), upload.uav_id, float(upload.t), int(upload.data_bytes),
                 float(upload.upload_s), int(upload.plan_id)))
        return cur.rowcount == 1

    def uploads(self) -> list[UploadRecord]:
        """Every upload recorded, in time order."""
        return [UploadRecord(int(s), u, float(t), int(b), float(d), int(p)) for s, u, t, b, d, p in
                self._db.execute("SELECT * FROM uploads ORDER BY t, sensor_id")]

    # -- dropped UAVs ---------------------------------------------------------------------
    def drop_uav(self, uav_id: str, reason: str, t: float) -> None:
        """Record that ``uav_id`` was dropped at ``t`` and why."""
        with self.transaction():
            self._db.execute("INSERT OR REPLACE INTO dropped VALUES (?, ?, ?)", (uav_id, reason, float(t)))

    def dropped(self) -> dict[str, DroppedUav]:
        """The dropped UAVs by id."""
        return {u: DroppedUav(u, r, float(t)) for u, r, t in self._db.execute("SELECT * FROM dropped")}
