"""A MAVLink connection to one vehicle: reader thread, GCS heartbeat, link health, telemetry.

The reader thread alone owns the pymavlink connection's lifetime: a stream link (TCP, serial)
that breaks is closed and reopened by it every ``reconnect_period_s`` (pymavlink's own
``autoreconnect`` is not used: it reconnects from whichever thread reads or writes, and two
threads at once left ``port`` None -> ``AttributeError: 'NoneType' object has no attribute
'connect'``). Sends while the link is down are dropped; the protocols' timeouts notice.
"""

from __future__ import annotations

import contextlib
import dataclasses
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Iterable, Iterator

from . import mavutil
from .protocol import CommandError, set_message_interval
from .signing import SigningKey, enable_signing, rejected_count

mav = mavutil.mavlink

#: Streams the backend needs (message id -> Hz); ArduCopter sends none until asked.
DEFAULT_STREAMS = {
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 2.0,
}
#: Streams used when the vehicle has them (ArduPilot's EKF report); a refusal is not an error.
OPTIONAL_STREAMS = {mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 1.0}

#: EKF_STATUS_REPORT flags an ArduPilot EKF needs before it can fly a mission: an absolute
#: horizontal position; EKF_CONST_POS_MODE set means it has none yet (measured on SITL 4.5.6:
#: 0xa7 for ~40 s after boot, then 0x33f).
EKF_POSITION_OK = mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_POS_HORIZ_ABS
PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK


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
    battery_time_s: float | None = None  # vehicle time (s since boot) of the battery reading
    boot_s: float | None = None  # vehicle time of the latest timestamped message
    prearm_ok: bool | None = None  # SYS_STATUS pre-arm bit; None: the vehicle does not report it
    ekf_flags: int | None = None  # EKF_STATUS_REPORT.flags; None: not reported
    status_text: str = ""  # the latest STATUSTEXT (e.g. why arming is refused)
    mission_current: int = -1
    mission_current_s: float | None = None  # vehicle time when ``mission_current`` last changed
    #: every MISSION_ITEM_REACHED (a repeat of the last one left out): (seq, vehicle time when it
    #: arrived, i.e. of the latest timestamped message before it in the stream)
    reached: list[tuple[int, float | None]] = field(default_factory=list)
    messages: int = 0

    @property
    def position_valid(self) -> bool:
        """GLOBAL_POSITION_INT reads 0,0 until GPS fix and EKF origin."""
        return self.position_time is not None and (self.lat != 0.0 or self.lon != 0.0)

    @property
    def ready_to_arm(self) -> bool:
        """The vehicle says it can arm: its pre-arm checks pass and its EKF has a position, as far
        as it reports either (a vehicle reporting neither: a valid position)."""
        ekf_ok = self.ekf_flags is None or (self.ekf_flags & EKF_POSITION_OK == EKF_POSITION_OK
                                            and not self.ekf_flags & mav.EKF_CONST_POS_MODE)
        return self.position_valid and self.prearm_ok is not False and ekf_ok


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
        t.position_time, t.boot_s = now, msg.time_boot_ms * 1e-3
    elif kind in ("SYS_STATUS", "BATTERY_STATUS"):
        if kind == "SYS_STATUS" and msg.onboard_control_sensors_present & PREARM:
            t.prearm_ok = bool(msg.onboard_control_sensors_health & PREARM)
        if msg.battery_remaining >= 0 and getattr(msg, "id", 0) == 0:
            t.battery_pct, t.battery_time_s = float(msg.battery_remaining), t.boot_s
    elif kind == "EKF_STATUS_REPORT":
        t.ekf_flags = msg.flags
    elif kind == "STATUSTEXT":
        t.status_text = msg.text
    elif kind == "MISSION_CURRENT":
        if msg.seq != t.mission_current:
            t.mission_current, t.mission_current_s = msg.seq, t.boot_s
    elif kind == "MISSION_ITEM_REACHED" and (not t.reached or t.reached[-1][0] != msg.seq):
        t.reached.append((msg.seq, t.boot_s))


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
                 signing_key: SigningKey | None = None, heartbeat_period_s: float = 1.0, baud: int = 57600,
                 reconnect_period_s: float = 1.0):
        self.connection, self.target_system, self.target_component = connection, target_system, target_component
        self._open_kw = {"baud": baud, "source_system": source_system, "source_component": source_component}
        self._signing_key = signing_key
        self.conn = self._open()  # raises OSError when a TCP peer is not listening
        self.heartbeat_period_s, self.reconnect_period_s = heartbeat_period_s, reconnect_period_s
        self.connected = True
        self.reconnects = 0
        self._telemetry = Telemetry()
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._subs: list[Subscription] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"mavlink-{connection}", daemon=True)
        self._thread.start()

    def _open(self):
        conn = mavutil.mavlink_connection(self.connection, retries=0, reconnect_delay=0, **self._open_kw)
        if self._signing_key is not None:
            enable_signing(conn, self._signing_key)
        if hasattr(conn, "handle_eof"):  # a stream link: report a broken stream, do not reconnect inside
            conn.handle_eof = conn.handle_disconnect = _broken
        return conn

    def send(self, msg) -> None:
        """Send an encoded message (signed if signing is on); dropped while the link is down."""
        with self._send_lock:
            if not self.connected:
                return
            try:
                self.conn.mav.send(msg)
            except OSError:
                pass  # the reader thread sees the broken stream and reconnects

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

    def forget_health(self) -> None:
        """Drop position, pre-arm and EKF state until the vehicle reports them again."""
        with self._lock:
            t = self._telemetry
            t.position_time = t.prearm_ok = t.ekf_flags = None

    def request_streams(self, rates: dict[int, float] | None = None, **kw) -> None:
        """Ask for each stream with MAV_CMD_SET_MESSAGE_INTERVAL (each ACK checked), then for the
        :data:`OPTIONAL_STREAMS` (a refusal ignored)."""
        for msg_id, hz in (DEFAULT_STREAMS if rates is None else rates).items():
            set_message_interval(self, msg_id, hz, **kw)
        for msg_id, hz in OPTIONAL_STREAMS.items():
            try:
                set_message_interval(self, msg_id, hz, **kw)
            except CommandError as exc:
                if exc.result is None:
                    raise

    @property
    def signatures_rejected(self) -> int:
        """Packets refused for a missing or bad signature."""
        return rejected_count(self.conn)

    def close(self) -> None:
        """Stop the reader thread and close the connection."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        with self._send_lock:
            self.connected = False
            _close(self.conn)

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
                self._reconnect()
                continue
            if msg is None or msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != self.target_system:
                continue
            with self._lock:
                update_telemetry(self._telemetry, msg, time.monotonic())
                subs = [s for s in self._subs if msg.get_type() in s.types]
            for s in subs:
                s.put(msg)

    def _reconnect(self) -> None:
        """Close the broken connection and reopen it until it opens or the link is closed."""
        with self._send_lock:
            self.connected = False
            _close(self.conn)
        while not self._stop.wait(self.reconnect_period_s):
            try:
                conn = self._open()
            except OSError:
                continue
            with self._send_lock:
                self.conn, self.connected = conn, True
                self.reconnects += 1
            return


def _broken() -> None:
    raise ConnectionResetError("MAVLink stream closed by the vehicle")


def _close(conn) -> None:
    try:
        conn.close()
    except (OSError, AttributeError):  # pymavlink's close() of a never-connected TCP port
        pass
