"""The coordinator's mission ledger: where every sensor stands, so that none is ever lost.

Each sensor is PENDING (waiting for a plan), ASSIGNED to a UAV by a plan, COLLECTED by a
UAV at a time (with the bytes it uploaded, once its upload report arrives), or ABANDONED with
a reason. A collected sensor stays collected whatever
happens later; :meth:`SensorLedger.finalize` ends every other sensor ABANDONED with a
reason. Each record counts the failed reads of its sensor: a sensor missed :data:`MAX_MISSES`
times is abandoned rather than re-planned once more. Unknown sensor ids raise ``ValueError`` naming the id.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Iterable, Iterator, Mapping


#: Failed reads of one sensor after which it is abandoned rather than re-planned once more.
MAX_MISSES = 2


class SensorState(enum.IntEnum):
    """Where a sensor stands in the mission."""

    PENDING = 0
    ASSIGNED = 1
    COLLECTED = 2
    ABANDONED = 3


@dataclass(frozen=True)
class SensorRecord:
    """One sensor's ledger entry (also the row published for it)."""

    sensor_id: int
    state: SensorState = SensorState.PENDING
    uav_id: str = ""  # ASSIGNED: the UAV it is assigned to; COLLECTED: the UAV that read it
    plan_id: int = -1  # ASSIGNED: the plan that assigned it
    time: float = -1.0  # COLLECTED: when it was read
    reason: str = ""  # ABANDONED: why
    note: str = ""  # the latest irregularity: a miss, a release, an unassigned collection
    misses: int = 0  # failed reads so far, whatever the state
    data_bytes: float = -1.0  # COLLECTED: bytes uploaded, as the UAV reported them (-1: no report yet)


class SensorLedger:
    """Every sensor's :class:`SensorRecord`, updated from plans and UAV reports."""

    def __init__(self, sensor_ids: Iterable[int]) -> None:
        self._records: dict[int, SensorRecord] = {}
        for sid in sensor_ids:
            sid = int(sid)
            if sid in self._records:
                raise ValueError(f"duplicate sensor id {sid}")
            self._records[sid] = SensorRecord(sid)
        self.plan_id = -1  # the latest plan applied
        self.version = 0  # counts the changes of any record or of the plan (what is published is older when lower)
        self._changed: set[int] = set(self._records)
        self._count_states()

    @classmethod
    def restore(cls, records: Iterable[SensorRecord], plan_id: int) -> SensorLedger:
        """The ledger as saved: ``records`` (from :meth:`take_changes` or :meth:`as_rows`) and
        the id of the latest plan applied."""
        records = list(records)
        ledger = cls(r.sensor_id for r in records)
        ledger._records = {r.sensor_id: r for r in records}
        ledger._changed.clear()
        ledger._count_states()
        ledger.plan_id = int(plan_id)
        return ledger

    def take_changes(self) -> list[SensorRecord]:
        """The records added or changed since the last call (all of them at first), by id."""
        changed, self._changed = sorted(self._changed), set()
        return [self._records[sid] for sid in changed]

    @classmethod
    def from_sensor_ids(cls, ids: Iterable[int]) -> SensorLedger:
        """A ledger with every sensor PENDING."""
        return cls(ids)

    def add_sensor(self, sensor_id: int) -> bool:
        """A sensor joined the network: PENDING; returns False when it was already known."""
        sid = int(sensor_id)
        if sid in self._records:
            return False
        self._records[sid] = SensorRecord(sid)
        self._changed.add(sid)
        self._counts[SensorState.PENDING] += 1
        self.version += 1
        return True

    def __contains__(self, sensor_id: object) -> bool:
        return sensor_id in self._records

    def __len__(self) -> int:
        return len(self._records)

    def __iter__(self) -> Iterator[int]:
        return iter(self._records)

    def get(self, sensor_id: int) -> SensorRecord:
        """The record of ``sensor_id``."""
        return self._records[self._known(sensor_id)]

    def ids(self, state: SensorState) -> list[int]:
        """Sorted ids of the sensors in ``state``."""
        return sorted(sid for sid, r in self._records.items() if r.state == state)

    def assigned_to(self, uav_id: str) -> list[int]:
        """Sorted ids of the sensors assigned to ``uav_id``."""
        return sorted(
            sid for sid, r in self._records.items()
            if r.state == SensorState.ASSIGNED and r.uav_id == uav_id
        )

    def apply_plan(
        self,
        plan_id: int,
        assignments: Mapping[str, Iterable[int]],
        abandoned: Mapping[int, str],
    ) -> None:
        """Apply a newer plan: each listed UAV's sensors replace its earlier ones (those it
        loses go back to PENDING), ``abandoned`` maps sensor -> reason; collected stays collected."""
        if plan_id <= self.plan_id:
            raise ValueError(f"plan {plan_id} is not newer than plan {self.plan_id}")
        owner: dict[int, str] = {}
        for uav_id, sids in assignments.items():
            for sid in sids:
                self._known(sid)
                if sid in owner:
                    raise ValueError(f"plan {plan_id} assigns sensor {sid} to {owner[sid]} and {uav_id}")
                owner[sid] = uav_id
        for sid in abandoned:
            self._known(sid)
            if sid in owner:
                raise ValueError(f"plan {plan_id} both assigns and abandons sensor {sid}")
        for sid, r in self._records.items():
            if r.state == SensorState.ASSIGNED and r.uav_id in assignments and sid not in owner:
                self._set(r, SensorState.PENDING, note=f"left out of {r.uav_id}'s route by plan {plan_id}")
        for sid, uav_id in owner.items():
            r = self._records[sid]
            if r.state != SensorState.COLLECTED:
                self._set(r, SensorState.ASSIGNED, uav_id=uav_id, plan_id=plan_id)
        for sid, reason in abandoned.items():
            r = self._records[sid]
            if r.state != SensorState.COLLECTED:
                self._set(r, SensorState.ABANDONED, reason=reason)
        self.plan_id = plan_id
        self.version += 1

    def mark_collected(self, uav_id: str, sensor_ids: Iterable[int], t: float) -> list[int]:
        """Record sensors read by ``uav_id`` at ``t`` (idempotent: the first report counts);
        returns the ids newly collected."""
        sids = [self._known(sid) for sid in sensor_ids]
        new = []
        for sid in sids:
            r = self._records[sid]
            if r.state == SensorState.COLLECTED:
                continue
            note = r.note
            if r.state != SensorState.ASSIGNED or r.uav_id != uav_id:
                note = f"collected by {uav_id} while {_describe(r)}"
            self._set(r, SensorState.COLLECTED, uav_id=uav_id, time=t, note=note)
            new.append(sid)
        return new

    def note_upload(self, uav_id: str, sensor_id: int, t: float, data_bytes: float) -> bool:
        """The upload report of a sensor ``uav_id`` collected: the read's time ``t`` and its
        bytes replace what the status said; returns False (nothing changed) for another UAV's
        or a not collected sensor."""
        r = self.get(sensor_id)
        if r.state != SensorState.COLLECTED or r.uav_id != uav_id:
            return False
        self._records[r.sensor_id] = replace(r, time=float(t), data_bytes=float(data_bytes))
        self._changed.add(r.sensor_id)
        self.version += 1
        return True

    def mark_missed(self, uav_id: str, sensor_id: int, reason: str, plan_id: int | None = None,
                    give_up_after: int = MAX_MISSES) -> bool:
        """A UAV could not read a sensor assigned to it: counted, and back to PENDING for
        re-planning, or ABANDONED ("not read: missed N times, last by …") at the
        ``give_up_after``-th miss; returns True when recorded.

        Ignored (returns False) unless the sensor is assigned to ``uav_id`` (and, when
        ``plan_id`` is given, by that plan), so stale or repeated reports change nothing.
        """
        r = self.get(sensor_id)
        if r.state != SensorState.ASSIGNED or r.uav_id != uav_id:
            return False
        if plan_id is not None and plan_id != r.plan_id:
            return False
        misses, note = r.misses + 1, f"missed by {uav_id}: {reason}"
        if misses >= give_up_after:
            self._set(r, SensorState.ABANDONED, note=note, misses=misses,
                      reason=f"not read: missed {misses} times, last by {uav_id}: {reason}")
        else:
            self._set(r, SensorState.PENDING, note=note, misses=misses)
        return True

    def release_uav(self, uav_id: str, reason: str) -> list[int]:
        """A UAV drops out: its still-assigned sensors go back to PENDING; returns their ids."""
        released = self.assigned_to(uav_id)
        for sid in released:
            self._set(self._records[sid], SensorState.PENDING, note=f"released from {uav_id}: {reason}")
        return released

    def finalize(self, reason_for_pending: str = "mission ended") -> list[int]:
        """End the mission: every sensor not collected is ABANDONED with a reason; returns
        the ids abandoned by this call."""
        ended = []
        for sid, r in self._records.items():
            if r.state in (SensorState.PENDING, SensorState.ASSIGNED):
                self._set(r, SensorState.ABANDONED, reason=f"{reason_for_pending} while {_describe(r)}")
                ended.append(sid)
        return sorted(ended)

    def counts(self) -> dict[str, int]:
        """Number of sensors in each state, keyed by lower-case state name (kept as records
        change: the coordinator asks on every check)."""
        return {state.name.lower(): n for state, n in self._counts.items()}

    def as_rows(self) -> list[SensorRecord]:
        """Every record, sorted by sensor id, for publishing."""
        return [self._records[sid] for sid in sorted(self._records)]

    def _known(self, sensor_id: int) -> int:
        sid = int(sensor_id)
        if sid not in self._records:
            raise ValueError(f"unknown sensor id {sensor_id}")
        return sid

    def _count_states(self) -> None:
        self._counts = {state: 0 for state in SensorState}
        for r in self._records.values():
            self._counts[r.state] += 1

    def _set(self, r: SensorRecord, state: SensorState, **fields) -> None:
        """Replace ``r`` with a record in ``state``; fields not given are reset (note and misses kept)."""
        self._records[r.sensor_id] = replace(
            SensorRecord(r.sensor_id, state, note=r.note, misses=r.misses), **fields
        )
        self._changed.add(r.sensor_id)
        self._counts[r.state] -= 1
        self._counts[state] += 1
        self.version += 1


def _describe(r: SensorRecord) -> str:
    """A sensor's standing, for notes and reasons."""
    if r.state == SensorState.ASSIGNED:
        return f"assigned to {r.uav_id} (plan {r.plan_id})"
    if r.state == SensorState.ABANDONED:
        return f"abandoned ({r.reason})"
    return f"pending ({r.note})" if r.note else "pending"
