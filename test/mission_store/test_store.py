"""The SQLite mission store: paths, resumption, and each kind of state surviving a reopen."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys

import pytest

from uav_fleet_planner.core.mission.ledger import SensorLedger, SensorState
from uav_fleet_planner.mission_store import (
    STATE_DIR_ENV,
    MissionStore,
    StoreError,
    UploadRecord,
    state_dir,
    store_path,
)


def test_state_dir_prefers_the_parameter_then_the_environment_then_ros_home(monkeypatch, tmp_path) -> None:
    """The parameter wins, then $UAV_FLEET_STATE_DIR, then $ROS_HOME/uav_fleet, then ~/.ros/uav_fleet."""
    monkeypatch.setenv(STATE_DIR_ENV, str(tmp_path / "env"))
    assert state_dir(str(tmp_path / "param")) == tmp_path / "param"
    assert state_dir() == tmp_path / "env"
    monkeypatch.delenv(STATE_DIR_ENV)
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "roshome"))
    assert state_dir() == tmp_path / "roshome" / "uav_fleet"
    monkeypatch.delenv("ROS_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert state_dir() == tmp_path / "home" / ".ros" / "uav_fleet"


def test_the_test_fixture_points_the_state_at_this_tests_folder(state_dir) -> None:
    """The autouse fixture gives each test its own state folder."""
    assert os.environ[STATE_DIR_ENV] == str(state_dir)
    assert store_path("m1", "/uav_1/uav_proxy") == state_dir / "m1" / "uav_1.uav_proxy.sqlite"


@pytest.mark.parametrize("bad", ["", "../x", "a/b", "a b", ".hidden"])
def test_a_mission_id_that_is_not_a_plain_name_is_refused_naming_the_parameter(bad) -> None:
    with pytest.raises(StoreError, match="parameter mission_id"):
        store_path(bad, "coordinator")


def test_state_survives_a_reopen_and_new_starts_clean(tmp_path) -> None:
    """Key/value, plans, ledger, uploads and drops are all back after a reopen; new=True forgets them."""
    path = tmp_path / "m" / "coordinator.sqlite"
    store = MissionStore(path)
    assert not store.resumed and store.next_plan_id() == 0
    store.put("clock", {"sim_s": 12.5})
    store.save_plan(0, '{"plan_id": 0}')
    store.save_plan(1, '{"plan_id": 1}')
    ledger = SensorLedger([1, 2, 3])
    ledger.apply_plan(0, {"uav_1": [1, 2]}, {3: "too far"})
    ledger.mark_collected("uav_1", [1], 40.0)
    store.save_records(ledger.as_rows())
    assert store.add_upload(UploadRecord(1, "uav_1", 40.0, 500000, 12.0, 0))
    assert not store.add_upload(UploadRecord(1, "uav_1", 41.0, 500000, 12.0, 0)), "a repeated report is one upload"
    store.drop_uav("uav_2", "status silent for 3.1 s", 50.0)
    store.close()

    again = MissionStore(path)
    assert again.resumed
    assert again.get("clock") == {"sim_s": 12.5} and again.get("missing", 7) == 7
    assert again.next_plan_id() == 2 and [i for i, _ in again.plans()] == [0, 1]
    assert again.records() == ledger.as_rows()
    assert again.records()[0].state == SensorState.COLLECTED and again.records()[2].reason == "too far"
    assert again.uploads() == [UploadRecord(1, "uav_1", 40.0, 500000, 12.0, 0)]
    assert again.dropped()["uav_2"].reason == "status silent for 3.1 s"
    again.close()

    fresh = MissionStore(path, new=True)
    assert not fresh.resumed and fresh.plans() == [] and fresh.records() == [] and fresh.get("clock") is None


def test_a_failed_transaction_writes_nothing(tmp_path) -> None:
    store = MissionStore(tmp_path / "s.sqlite")
    with pytest.raises(RuntimeError):
        with store.transaction():
            store.put("a", 1)
            store.save_plan(0, "{}")
            raise RuntimeError("boom")
    assert store.get("a") is None and store.plans() == []


_WRITER = """
import sys, time
from uav_fleet_planner.mission_store import MissionStore
store = MissionStore(sys.argv[1])
store.put("position", [1.0, 2.0])
store.save_plan(4, "{}")
print("written", flush=True)
time.sleep(60)
"""


def test_a_commit_survives_kill_minus_nine_of_its_process(tmp_path) -> None:
    """What a writer committed is on disk even when the writer is killed with SIGKILL."""
    path = str(tmp_path / "k.sqlite")
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, path], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "written"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    store = MissionStore(path)
    assert store.get("position") == [1.0, 2.0] and store.next_plan_id() == 5
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_an_unwritable_state_dir_is_a_clear_error(tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(StoreError, match=str(blocker)):
        MissionStore(blocker / "m" / "planner.sqlite")
