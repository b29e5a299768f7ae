"""A MAVLink connection to one vehicle: reader thread, GCS heartbeat, link health, telemetry."""

from __future__ import annotations

import contextlib
import dataclasses
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Iterable, Iterator

from . import mavutil
from .protocol import set_message_interval
from .signing import SigningKey, enable_signing, rejected_count

mav = mavutil.mavlink

#: Streams the backend needs (message id -> Hz); ArduCopter sends none until asked.
DEFAULT_STREAMS = {
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 2.0,
}


@dataclass
class Telemetry:
    """What the vehicle last reported; times are ``time.monotonic()`` of reception."""

    heartbeat_time: float | None = None
    autopilot: int = mav.MAV_AUTOPILOT_INVALID
    mode: str = ""
    custom_mode: int = 0
    armed: bool = False
    system_status: int = mav.MAV_STATE_UNINIT
    lat: float = 0.0
    lon: float = 0.0
    alt_msl: float = 0.0
    rel_alt: float = 0.0
    position_time: float | None = None
    battery_pct: float | None = None
    mission_current: int = -1
    reached: list[int] = field(default_factory=list)  # MISSION_ITEM_REACHED seqs, de-duplicated
    messages: int = 0

    @property
    def position_valid(self) -> bool:
        """GLOBAL_POSITION_INT reads 0,0 until GPS fix and EKF origin."""
        return self.position_time is not None and (self.lat != 0.0 or self.lon != 0.0)


def update_telemetry(t: Telemetry, msg, now: float) -> None:
    """Fold one message from the vehicle into ``t``."""
    kind = msg.get_type()
    t.messages += 1
    if kind == "HEARTBEAT":
        if msg.type == mav.MAV_TYPE_GCS or msg.autopilot == mav.MAV_AUTOPILOT_INVALID:
            return
        t.heartbeat_time, t.autopilot = now, msg.autopilot
        t.custom_mode, t.system_status = msg.custom_mode, msg.system_status
        t.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        t.mode = mavutil.mode_string_v10(msg)
    elif kind == "GLOBAL_POSITION_INT":
        t.lat, t.lon = msg.lat * 1e-7, msg.lon * 1e-7
        t.alt_msl, t.rel_alt = msg.alt * 1e-3, msg.relative_alt * 1e-3
        t.position_time = now
    elif kind in ("SYS_STATUS", "BATTERY_STATUS"):
        if msg.battery_remaining >= 0 and getattr(msg, "id", 0) == 0:
            t.battery_pct = float(msg.battery_remaining)
    elif kind == "MISSION_CURRENT":
        t.mission_current = msg.seq
    elif kind == "MISSION_ITEM_REACHED" and msg.seq not in t.reached:
        t.reached.append(msg.seq)


class Subscription:
    """Messages of some types from the reader thread, in arrival order."""

    def __init__(self, types: Iterable[str]):
        self.types = frozenset(types)
        self._q: queue.Queue = queue.Queue()

    def put(self, msg) -> None:
        self._q.put(msg)

    def get(self, timeout: float):
        """The next message, or None after ``timeout`` s."""
        try:
            return self._q.get(timeout=max(0.0, timeout))
        except queue.Empty:
            return None


class MavLink:
    """One vehicle over ``connection`` (``udpin:``, ``udpout:``, ``tcp:``, a serial device, ...)."""

    def __init__(self, connection: str, target_system: int = 1, target_component: int = 1,
                 source_system: int = 255, source_component: int = mav.MAV_COMP_ID_MISSIONPLANNER,
                 signing_key: SigningKey | None = None, heartbeat_period_s: float = 1.0, baud: int = 57600):
        self.connection, self.target_system, self.target_component = connection, target_system, target_component
        self.conn = mavutil.mavlink_connection(connection, baud=baud, source_system=source_system,
                                               source_component=source_component, autoreconnect=True)
        if signing_key is not None:
            enable_signing(self.conn, signing_key)
        self.heartbeat_period_s = heartbeat_period_s
        self._telemetry = Telemetry()
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._subs: list[Subscription] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"mavlink-{connection}", daemon=True)
        self._thread.start()

    def send(self, msg) -> None:
        """Send an encoded message (signed if signing is on)."""
        with self._send_lock:
            self.conn.mav.send(msg)

    @contextlib.contextmanager
    def subscribe(self, types: Iterable[str]) -> Iterator[Subscription]:
        """Receive copies of the given message types while the ``with`` block runs."""
        sub = Subscription(types)
        with self._lock:
            self._subs.append(sub)
        try:
            yield sub
        finally:
            with self._lock:
                self._subs.remove(sub)

    def telemetry(self) -> Telemetry:
        """A snapshot of the telemetry (safe to read from any thread)."""
        with self._lock:
            return dataclasses.replace(self._telemetry, reached=list(self._telemetry.reached))

    def heartbeat_age(self) -> float | None:
        """Seconds since the vehicle's last HEARTBEAT, None if none yet."""
        with self._lock:
            t = self._telemetry.heartbeat_time
        return None if t is None else time.monotonic() - t

    def wait_heartbeat(self, timeout: float) -> bool:
        """Block until a vehicle HEARTBEAT has arrived (True) or ``timeout`` s passed (False)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not self._stop.is_set():
            if self.heartbeat_age() is not None:
                return True
            time.sleep(0.02)
        return self.heartbeat_age() is not None

    def request_streams(self, rates: dict[int, float] | None = None, **kw) -> None:
        """Ask for each stream with MAV_CMD_SET_MESSAGE_INTERVAL (each ACK checked)."""
        for msg_id, hz in (DEFAULT_STREAMS if rates is None else rates).items():
            set_message_interval(self, msg_id, hz, **kw)

    @property
    def signatures_rejected(self) -> int:
        """Packets refused for a missing or bad signature."""
        return rejected_count(self.conn)

    def close(self) -> None:
        """Stop the reader thread and close the connection."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.conn.close()

    def _send_heartbeat(self) -> None:
        self.send(self.conn.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                 mav.MAV_STATE_ACTIVE))

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._send_heartbeat()
                next_hb = now + self.heartbeat_period_s
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.05)
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.05)
                continue
            if msg is None or msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != self.target_system:
                continue
            with self._lock:
                update_telemetry(self._telemetry, msg, time.monotonic())
                subs = [s for s in self._subs if msg.get_type() in s.types]
            for s in subs:
                s.put(msg)
