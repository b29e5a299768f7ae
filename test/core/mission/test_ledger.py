"""The coordinator's sensor ledger: plans, reports, drop-outs and the never-lose-a-sensor invariant."""

from __future__ import annotations

import numpy as np
import pytest

from uav_fleet_planner.core.mission.ledger import MAX_MISSES, SensorLedger, SensorState

P, A, C, X = SensorState.PENDING, SensorState.ASSIGNED, SensorState.COLLECTED, SensorState.ABANDONED


def states(ledger: SensorLedger) -> dict[int, SensorState]:
    return {r.sensor_id: r.state for r in ledger.as_rows()}


def test_plan_collect_miss_release_finalize():
    led = SensorLedger.from_sensor_ids(range(6))
    assert led.counts() == {"pending": 6, "assigned": 0, "collected": 0, "abandoned": 0}
    led.apply_plan(1, {"a": [0, 1], "b": [2, 3]}, {5: "out of reach"})
    assert states(led) == {0: A, 1: A, 2: A, 3: A, 4: P, 5: X}
    assert led.get(2).uav_id == "b" and led.get(2).plan_id == 1 and led.get(5).reason == "out of reach"
    assert led.mark_collected("a", [0], 10.0) == [0]
    assert led.mark_collected("a", [0], 20.0) == []  # idempotent
    assert led.get(0).time == 10.0 and led.get(0).uav_id == "a"
    assert led.mark_missed("a", 1, "sensor 1 dead")
    assert not led.mark_missed("a", 1, "sensor 1 dead")  # repeated report
    assert not led.mark_missed("a", 2, "not its sensor")
    assert led.get(1).state == P and "sensor 1 dead" in led.get(1).note
    assert led.release_uav("b", "status silent for 5.0 s") == [2, 3]
    assert led.ids(P) == [1, 2, 3, 4] and led.assigned_to("b") == []
    led.apply_plan(2, {"a": [1, 2, 3, 4, 0], "c": [5]}, {})
    assert states(led) == {0: C, 1: A, 2: A, 3: A, 4: A, 5: A}  # collected stays, abandoned revived
    led.mark_collected("c", [3], 30.0)  # read by a UAV it was not assigned to
    assert led.get(3).state == C and led.get(3).uav_id == "c" and "assigned to a (plan 2)" in led.get(3).note
    led.apply_plan(3, {"a": [2]}, {1: "battery"})  # a's new route drops sensor 4
    assert states(led) == {0: C, 1: X, 2: A, 3: C, 4: P, 5: A}
    assert "left out of a's route by plan 3" in led.get(4).note
    assert led.finalize() == [2, 4, 5]
    assert led.counts() == {"pending": 0, "assigned": 0, "collected": 2, "abandoned": 4}
    assert led.get(2).reason == "mission ended while assigned to a (plan 3)"
    assert led.get(4).reason.startswith("mission ended while pending (left out")


def test_stale_miss_with_plan_id_is_ignored():
    led = SensorLedger.from_sensor_ids([1])
    led.apply_plan(1, {"a": [1]}, {})
    led.apply_plan(2, {"a": [1]}, {})
    assert not led.mark_missed("a", 1, "old report", plan_id=1)
    assert led.mark_missed("a", 1, "new report", plan_id=2)


def test_errors_name_the_id():
    led = SensorLedger.from_sensor_ids([1, 2])
    with pytest.raises(ValueError, match="unknown sensor id 7"):
        led.mark_collected("a", [1, 7], 0.0)
    assert led.get(1).state == P  # nothing applied from the failed call
    with pytest.raises(ValueError, match="unknown sensor id 8"):
        led.apply_plan(1, {"a": [8]}, {})
    with pytest.raises(ValueError, match="unknown sensor id 9"):
        led.mark_missed("a", 9, "x")
    with pytest.raises(ValueError, match="unknown sensor id 9"):
        led.get(9)
    with pytest.raises(ValueError, match="sensor 1 to a and b"):
        led.apply_plan(1, {"a": [1], "b": [1]}, {})
    with pytest.raises(ValueError, match="duplicate sensor id 3"):
        SensorLedger.from_sensor_ids([3, 3])
    led.apply_plan(4, {}, {})
    with pytest.raises(ValueError, match="plan 4 is not newer than plan 4"):
        led.apply_plan(4, {}, {})


def test_restore_gives_back_the_saved_ledger_and_changes_are_tracked():
    """take_changes() returns what changed since its last call; restore() rebuilds the ledger from it."""
    led = SensorLedger.from_sensor_ids(range(4))
    assert [r.sensor_id for r in led.take_changes()] == [0, 1, 2, 3]
    led.apply_plan(0, {"a": [0, 1]}, {3: "unreachable"})
    led.mark_collected("a", [0], 12.0)
    assert [r.sensor_id for r in led.take_changes()] == [0, 1, 3] and led.take_changes() == []
    again = SensorLedger.restore(led.as_rows(), led.plan_id)
    assert again.as_rows() == led.as_rows() and again.plan_id == 0 and again.take_changes() == []
    assert states(again) == {0: C, 1: A, 2: P, 3: X}


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_never_lose_a_sensor_on_random_operations(seed):
    rng = np.random.default_rng(seed)
    n, uavs = 30, ["a", "b", "c"]
    led = SensorLedger.from_sensor_ids(range(n))
    plan_id, collected = 0, {}
    for _ in range(60):
        op = rng.integers(4)
        if op == 0:
            plan_id += 1
            perm = rng.permutation(n)
            cut = np.sort(rng.integers(0, n + 1, size=4))
            assignments = {u: perm[cut[i]:cut[i + 1]].tolist() for i, u in enumerate(uavs)
                           if rng.random() < 0.8}
            abandoned = {int(s): "no room" for s in perm[cut[3]:]}
            led.apply_plan(plan_id, assignments, abandoned)
        elif op == 1:
            sids = rng.choice(n, size=rng.integers(1, 4), replace=False).tolist()
            led.mark_collected(str(rng.choice(uavs)), sids, float(rng.uniform(0, 100)))
        elif op == 2:
            led.mark_missed(str(rng.choice(uavs)), int(rng.integers(n)), "missed")
        else:
            led.release_uav(str(rng.choice(uavs)), "dropped out")
        counts = led.counts()
        assert sum(counts.values()) == n
        assert counts == {s.name.lower(): sum(r.state == s for r in led.as_rows()) for s in SensorState}  # as kept
        for r in led.as_rows():  # once collected, always collected, by the same UAV at the same time
            if r.sensor_id in collected:
                assert (r.state, r.uav_id, r.time) == collected[r.sensor_id]
            elif r.state == C:
                collected[r.sensor_id] = (r.state, r.uav_id, r.time)
            if r.state == A:
                assert r.uav_id in uavs and 1 <= r.plan_id <= plan_id
    before = led.counts()
    assert before["pending"] + before["assigned"] + before["abandoned"] > 0
    assert len(led.finalize()) == before["pending"] + before["assigned"]
    rows = led.as_rows()
    assert [r.sensor_id for r in rows] == list(range(n))
    assert all(r.state in (C, X) for r in rows)
    assert all(r.reason for r in rows if r.state == X)
    assert all(r.uav_id and r.time >= 0 for r in rows if r.state == C)
    assert {r.sensor_id for r in rows if r.state == C} == set(collected)


def test_misses_are_counted_per_sensor_and_the_last_one_abandons_it() -> None:
    """Each miss is counted on the sensor's record (kept through re-plans and restored with the
    ledger); the first sends it back to PENDING, the MAX_MISSES-th abandons it with the reason."""
    led = SensorLedger.from_sensor_ids([1, 2, 3])
    led.apply_plan(0, {"uav_1": [1, 2, 3]}, {})
    led.mark_collected("uav_1", [3], 5.0)
    assert MAX_MISSES == 2
    assert led.mark_missed("uav_1", 1, "no answer", plan_id=0)
    assert (led.get(1).state, led.get(1).misses) == (P, 1)
    led.apply_plan(1, {"uav_2": [1]}, {})
    restored = SensorLedger.restore(led.as_rows(), led.plan_id)  # as a restarted coordinator has it
    assert (restored.get(1).state, restored.get(1).misses) == (A, 1)
    assert not restored.mark_missed("uav_2", 3, "collected already")  # not assigned: nothing counted
    assert restored.mark_missed("uav_2", 1, "hello refused", plan_id=1)
    r = restored.get(1)
    assert (r.state, r.misses, r.reason) == (X, 2, "not read: missed 2 times, last by uav_2: hello refused")
    assert restored.get(2).misses == 0 and restored.get(3).state == C


def test_the_store_keeps_the_miss_count(tmp_path) -> None:
    """The miss count is persisted with the record (a file of an older schema gains the column)."""
    import sqlite3

    from uav_fleet_planner.mission_store import MissionStore

    old = tmp_path / "old.sqlite"
    db = sqlite3.connect(old)
    db.execute("CREATE TABLE sensors (sensor_id INTEGER PRIMARY KEY, state INTEGER NOT NULL, uav_id TEXT NOT NULL, "
               "plan_id INTEGER NOT NULL, time REAL NOT NULL, reason TEXT NOT NULL, note TEXT NOT NULL)")
    db.execute("INSERT INTO sensors VALUES (1, 0, '', -1, -1.0, '', '')")
    db.commit()
    db.close()
    store = MissionStore(old)
    assert store.records()[0].misses == 0
    led = SensorLedger.restore(store.records(), -1)
    led.apply_plan(0, {"uav_1": [1]}, {})
    led.mark_missed("uav_1", 1, "no answer")
    store.save_records(led.take_changes())
    store.close()
    assert MissionStore(old).records()[0].misses == 1


def test_an_upload_report_sets_the_read_time_and_bytes_and_is_stored(tmp_path) -> None:
    """The status marks a sensor collected at its stamp; the upload report of that UAV then gives
    the read's own time and bytes (kept across a store round trip); another UAV's report changes nothing."""
    from uav_fleet_planner.mission_store import MissionStore

    led = SensorLedger.from_sensor_ids([1, 2])
    led.apply_plan(0, {"uav_1": [1, 2]}, {})
    led.mark_collected("uav_1", [1], 40.0)
    assert led.get(1).data_bytes == -1.0
    assert led.note_upload("uav_1", 1, 37.5, 12_345.0)
    assert not led.note_upload("uav_2", 1, 39.0, 1.0)
    assert not led.note_upload("uav_1", 2, 39.0, 1.0)  # not collected yet
    r = led.get(1)
    assert (r.time, r.data_bytes) == (37.5, 12_345.0)
    store = MissionStore(tmp_path / "m.sqlite")
    store.save_records(led.take_changes())
    store.close()
    again = MissionStore(tmp_path / "m.sqlite").records()
    assert (again[0].time, again[0].data_bytes) == (37.5, 12_345.0) and again[1].data_bytes == -1.0
