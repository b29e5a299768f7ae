"""What the fleet uses of a UAV status, field by field: only what cannot be true is refused.

A status is a report of a vehicle that flies whatever the graph thinks of it, so it is used as
far as it can be. The whole status is refused only when it is not this UAV's (another UAV's id
on its topic) or means nothing (an unknown state). A single field that cannot be true — a
non-finite position, a non-finite or negative battery, missed sensors without their reasons,
sensor ids nobody knows — is left out and the rest of the status is used: its position, state
and collected sensors still count. A battery above the scenario's stated endurance is
plausible (a bigger or fresher pack than assumed): it is accepted and planned as at most the
endurance, with a note to report once.

The nodes translate a message into :class:`StatusReading` and apply the :class:`StatusVerdict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Collection

from .vehicle import VehicleState


@dataclass(frozen=True)
class StatusReading:
    """The fields of a UAV status that the checks look at."""

    uav_id: str
    state: int
    x: float
    y: float
    z: float
    battery_s: float
    sensors_collected: tuple[int, ...] = ()
    sensors_missed: tuple[int, ...] = ()
    missed_reasons: tuple[str, ...] = ()


@dataclass(frozen=True)
class StatusVerdict:
    """What of a status is used.

    ``refused``: why the whole status is not used ("" when it is). ``battery_s``: the battery
    to plan with (the reading, at most the endurance), None when the reading cannot be true.
    ``problems``: each field left out, and why. ``capped``: the note for a battery above the
    endurance ("" when it is not)."""

    refused: str = ""
    position_ok: bool = True
    battery_s: float | None = None
    missed_ok: bool = True
    unknown_sensors: tuple[int, ...] = ()
    problems: tuple[str, ...] = field(default=())
    capped: str = ""

    @property
    def used(self) -> bool:
        return not self.refused


def check_status(reading: StatusReading, topic_uav: str, endurance_s: float,
                 known_sensors: Collection[int] | None = None) -> StatusVerdict:
    """The verdict on ``reading``, received on ``topic_uav``'s status topic; ``known_sensors``
    (None: not checked) are the sensor ids a collected or missed id may name (only looked up:
    a set is not copied per status)."""
    if reading.uav_id != topic_uav:
        return StatusVerdict(refused=f"status for {reading.uav_id!r} on {topic_uav}'s topic")
    try:
        VehicleState(reading.state)
    except ValueError:
        return StatusVerdict(refused=f"status of {topic_uav}: unknown state {reading.state}")
    problems = []
    position_ok = all(math.isfinite(v) for v in (reading.x, reading.y, reading.z))
    if not position_ok:
        problems.append(f"position ({reading.x:g}, {reading.y:g}, {reading.z:g}) is not finite")
    battery, capped = reading.battery_s, ""
    if not math.isfinite(battery) or battery < 0:
        problems.append(f"battery {battery:g} s cannot be true")
        battery = None
    elif battery > endurance_s:
        capped = (f"{topic_uav} reports {battery:.0f} s of battery, more than its endurance {endurance_s:g} s: "
                  f"planning with {endurance_s:g} s")
        battery = float(endurance_s)
    missed_ok = len(reading.sensors_missed) == len(reading.missed_reasons)
    if not missed_ok:
        problems.append(f"{len(reading.sensors_missed)} missed sensors but {len(reading.missed_reasons)} reasons")
    unknown: tuple[int, ...] = ()
    if known_sensors is not None:
        unknown = tuple(sorted(i for i in {*reading.sensors_collected, *reading.sensors_missed}
                               if i not in known_sensors))
        if unknown:
            more = f" and {len(unknown) - 5} more" if len(unknown) > 5 else ""
            problems.append(f"unknown sensor id(s) {list(unknown[:5])}{more}")
    return StatusVerdict(position_ok=position_ok, battery_s=battery, missed_ok=missed_ok, unknown_sensors=unknown,
                         problems=tuple(f"status of {topic_uav}: {p}" for p in problems), capped=capped)


def battery_kept(previous_s: float | None, previous_t: float, t: float, airborne: bool, endurance_s: float) -> float:
    """The battery to plan with when a status's own reading cannot be true: the previous good
    reading (taken at ``previous_t``), less the time flown since when ``airborne``; with none,
    the stated endurance (as for a UAV never heard from)."""
    if previous_s is None:
        return float(endurance_s)
    return max(0.0, previous_s - (max(0.0, t - previous_t) if airborne else 0.0))
