"""The hello/upload outcomes a proxy has still to report, whatever its backend keeps.

A backend that keeps every :class:`Upload` (``.uploads``, the sim) hands them over in order;
for one that only reports what its status says (``.uploads`` None; MAVLink: ``collected`` and ``missed``), each
sensor read or missed is turned into one Upload, once: at the time, with the hover and the bytes,
its :class:`Read` in ``.reads`` gives (MAVLink: the vehicle's hover, from its own mission progress),
else when the status said so. :class:`UploadOutcomes` remembers what was handed over, as
JSON-ready data for the proxy's mission store.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

from ..core.vehicle import VehicleStatus

if TYPE_CHECKING:
    from .base import VehicleBackend


@dataclass(frozen=True)
class Upload:
    """The outcome of one hello/upload at a waypoint (what ``SensorData`` publishes)."""

    t: float  # when it ended
    sensor_id: int
    ok: bool
    data_bytes: float  # bytes read (0 unless ok)
    upload_s: float  # hover time it took
    reason: str = ""  # why not ok


@dataclass(frozen=True)
class Read:
    """How a read known from a status happened: ``t`` when it ended (node clock), the hover it
    took (s), the bytes uploaded (None: unknown, the sensor's size then)."""

    t: float
    hover_s: float
    data_bytes: float | None = None


@dataclass
class UploadOutcomes:
    """What of a backend's outcomes has been handed over; ``sizes`` (sensor id -> bytes) gives
    the bytes of a read known only from a status."""

    sizes: Mapping[int, float]
    uploads_seen: int = 0  # of the backend's ``.uploads``
    reported: set[tuple[int, bool, str]] = field(default_factory=set)  # (sensor, ok, reason) from statuses
    sortie: int = 0  # the sortie ``reported`` is of (a new one reads the sensors afresh)

    def new(self, backend: VehicleBackend, status: VehicleStatus, now: float) -> list[Upload]:
        """The outcomes not handed over yet: the backend's ``.uploads`` when it keeps them, else
        the sensors newly collected or missed in ``status``, each read as its ``.reads`` entry
        (of the status's sortie) says, else at ``now`` with no hover time."""
        uploads = backend.uploads
        if uploads is not None:
            new, self.uploads_seen = uploads[self.uploads_seen:], len(uploads)
            return list(new)
        if status.sortie != self.sortie:
            self.reported, self.sortie = set(), status.sortie
        new, reads = [], backend.reads or {}
        for sid in status.collected:
            if (sid, True, "") not in self.reported:
                self.reported.add((sid, True, ""))
                r = reads.get((status.sortie, sid), Read(now, 0.0))
                size = self.sizes.get(sid, 0.0) if r.data_bytes is None else r.data_bytes
                new.append(Upload(r.t, sid, True, size, r.hover_s))
        for sid, reason in sorted(status.missed.items()):
            if (sid, False, reason) not in self.reported:
                self.reported.add((sid, False, reason))
                new.append(Upload(now, sid, False, 0.0, 0.0, reason))
        return new

    def read(self) -> list[int]:
        """Sensors reported read, from statuses."""
        return sorted(sid for sid, ok, _ in self.reported if ok)

    def to_data(self) -> dict:
        return {"uploads_seen": self.uploads_seen, "reported": sorted(self.reported), "sortie": self.sortie}

    def restore(self, data: Mapping) -> None:
        """Put back what :meth:`to_data` saved."""
        self.uploads_seen = data["uploads_seen"]
        self.reported = {tuple(r) for r in data["reported"]}
        self.sortie = data.get("sortie", 0)
