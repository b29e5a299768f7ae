"""A MAVLink vehicle emulator that behaves, on a real socket, the way ArduCopter (or PX4) does.

HEARTBEAT at 1 Hz and nothing else until streams are asked for with MAV_CMD_SET_MESSAGE_INTERVAL;
GLOBAL_POSITION_INT reads 0,0 until a GPS fix; GUIDED and arming are refused before a valid
position (and GUIDED falls back to STABILIZE while the EKF settles); mission upload driven by
MISSION_REQUEST_INT (or legacy MISSION_REQUEST) with re-requests on timeout and
INVALID_SEQUENCE for a wrong item; kinematic flight (time-scaled), holds, MISSION_ITEM_REACHED,
battery drain (and charge, disarmed, on a charging pad); ``time_boot_ms`` in simulated time (as
SITL's with ``--speedup``), each hover recorded in it (:attr:`VehicleEmulator.hovers`); GUIDED, LOITER and BRAKE hold where the
vehicle is; optional packet drop, signing, mission NACK, arming denial and refused modes (``deny_modes``); a fence (mission type FENCE,
stored as uploaded, read back) and parameters (PARAM_REQUEST_READ / PARAM_SET -> PARAM_VALUE;
ArduCopter's FENCE_* defaults, any other name set by PARAM_SET).

What it learnt from ArduCopter 4.5.6 SITL (docs/sitl.md): uploads are driven by
the legacy MISSION_REQUEST; uploaded item 0 is discarded and home kept there (frame 0, MSL);
NAV_WAYPOINT holds are stored as whole seconds (truncated); items are written as they arrive,
so a mission replaced in AUTO is flown half-old, half-new, a replaced current item restarts,
and if the running item ends mid-upload the mission completes and the vehicle loiters; after
touchdown it disarms ``disarm_delay_s`` later and resets MISSION_CURRENT to 1 just before the
HEARTBEAT shows it disarmed; pre-arm checks (SYS_STATUS pre-arm bit, EKF_STATUS_REPORT flags
0xa7 -> 0x33f) pass ``prearm_delay_s`` after the position appears, and an ARM before that is
refused (MAV_RESULT_FAILED + a "PreArm:" STATUSTEXT).

Run standalone: ``python -m uav_fleet_planner.testing.emulator --connection udpout:127.0.0.1:14550``.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import threading
import time
from dataclasses import dataclass

import pymap3d

from ..mavlink import mavutil
from ..mavlink.signing import SigningKey, enable_signing, rejected_count

mav = mavutil.mavlink

COPTER_MODES = {"STABILIZE": 0, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "BRAKE": 17}
#: Internal (ArduCopter) mode name -> PX4 (main mode, sub mode).
PX4_MODES = {"STABILIZE": (3, 0), "GUIDED": (4, 3), "AUTO": (4, 4), "RTL": (4, 5), "LAND": (4, 6)}
NEEDS_POSITION = {"GUIDED", "AUTO", "RTL", "LOITER", "BRAKE"}
STREAMABLE = {mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_SYS_STATUS,
              mav.MAVLINK_MSG_ID_BATTERY_STATUS, mav.MAVLINK_MSG_ID_MISSION_CURRENT,
              mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT}
#: EKF_STATUS_REPORT flags ArduCopter SITL reports before and after its EKF uses GPS.
EKF_NO_POSITION, EKF_POSITION = 0xA7, 0x33F
TICK_S = 0.005


@dataclass
class EmulatorConfig:
    """Behaviour of one emulated vehicle; ``*_s`` wall-clock seconds unless noted."""

    connection: str
    autopilot: str = "ardupilot"  # or "px4"
    system_id: int = 1
    component_id: int = 1
    home_lat: float = -35.363261
    home_lon: float = 149.165230
    home_alt: float = 584.0
    speed_mps: float = 10.0  # horizontal, simulated time
    climb_mps: float = 3.0
    descent_mps: float = 2.0
    rtl_alt_m: float = 15.0
    time_scale: float = 1.0  # simulated seconds per wall second
    gps_fix_delay_s: float = 0.5
    ekf_settle_s: float = 0.3  # after the fix: GUIDED accepted but falls back to STABILIZE
    prearm_delay_s: float = 0.5  # after the fix: pre-arm checks fail, ARM refused
    disarm_delay_s: float = 2.0  # simulated s from touchdown to disarm
    battery_drain_pct_s: float = 0.05  # per simulated second armed
    charge_pct_s: float = 0.0  # per simulated second disarmed (on a charging pad)
    heartbeat_hz: float = 1.0
    item_timeout_s: float = 0.3  # re-request a mission item after this
    item_retries: int = 20
    legacy_requests: bool | None = None  # MISSION_REQUEST instead of _INT; None = as the autopilot does (ArduPilot)
    drop_rate: float = 0.0  # each direction
    seed: int = 0
    signing_key: SigningKey | None = None
    mission_result: int = mav.MAV_MISSION_ACCEPTED  # e.g. MAV_MISSION_NO_SPACE to NACK uploads
    deny_arming: bool = False
    deny_modes: tuple[str, ...] = ()  # modes DO_SET_MODE refuses with MAV_RESULT_DENIED (e.g. "BRAKE")
    params: tuple[tuple[str, float], ...] = (("FENCE_ENABLE", 0.0), ("FENCE_TYPE", 7.0), ("FENCE_ACTION", 1.0))
    read_only_params: tuple[str, ...] = ()  # PARAM_SET leaves these as they are (answers their value)


class VehicleEmulator:
    """One emulated vehicle; ``start()`` runs it in a thread, ``stop()`` ends it."""

    def __init__(self, config: EmulatorConfig):
        if config.autopilot not in ("ardupilot", "px4"):
            raise ValueError(f"unknown autopilot {config.autopilot!r}")
        self.cfg = config
        self.conn = mavutil.mavlink_connection(config.connection, source_system=config.system_id,
                                               source_component=config.component_id)
        if config.signing_key is not None:
            enable_signing(self.conn, config.signing_key)
        self._rng = random.Random(config.seed)
        self._legacy = config.autopilot == "ardupilot" if config.legacy_requests is None else config.legacy_requests
        self.arm_refusals = 0  # ARM commands refused by the pre-arm checks
        self._disarm_at: float | None = None  # simulated time of the disarm after touchdown
        self._first_item = 1 if config.autopilot == "ardupilot" else 0
        self.mode = "STABILIZE"
        self.modes: list[str] = [self.mode]  # every mode set by a command, in order
        self.armed = False
        self.e = self.n = self.u = 0.0
        self.battery_pct = 100.0
        self.mission: list = []  # MISSION_ITEM_INT messages as received
        self.fence: list = []  # the fence's MISSION_ITEM_INT messages, once a whole upload arrived
        self._fence_upload: dict | None = None
        self.params: dict[str, float] = dict(config.params)
        self.current = self._first_item
        self.reached: list[int] = []
        self.hovers: list[tuple[int, float, float]] = []  # (seq, start, end) of each hold done, in boot time (s)
        self._hover_start = 0.0
        self.sent = 0
        self.dropped = 0  # both directions
        self.received: dict[str, int] = {}
        self._hold_end: float | None = None
        self._complete = False  # the last mission item is done
        self._guided_revert_at: float | None = None
        self._streams: dict[int, list[float]] = {}  # msg id -> [interval, next due]
        self._upload: dict | None = None
        self._last_upload_count = 0
        self._sim_t = 0.0  # simulated seconds since boot (time_boot_ms)
        self._t0 = self._run_t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- public ---------------------------------------------------------------------------------
    def start(self) -> "VehicleEmulator":
        self._thread = threading.Thread(target=self.run, name="mav-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.conn.close()

    def __enter__(self) -> "VehicleEmulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def position_valid(self) -> bool:
        return time.monotonic() - self._t0 >= self.cfg.gps_fix_delay_s

    @property
    def ready_to_arm(self) -> bool:
        return time.monotonic() - self._t0 >= self.cfg.gps_fix_delay_s + self.cfg.prearm_delay_s

    @property
    def signatures_rejected(self) -> int:
        return rejected_count(self.conn)

    def monotonic_of(self, boot_s: float) -> float:
        """The ``time.monotonic()`` at which the emulator's boot time was ``boot_s``."""
        return self._run_t0 + boot_s / self.cfg.time_scale

    def latlon(self) -> tuple[float, float, float]:
        """Current latitude, longitude, altitude MSL."""
        return pymap3d.enu2geodetic(self.e, self.n, self.u, self.cfg.home_lat, self.cfg.home_lon, self.cfg.home_alt)

    def run(self, duration_s: float | None = None) -> None:
        """The emulator loop (``start()`` runs it in a thread)."""
        end = None if duration_s is None else time.monotonic() + duration_s
        last = next_hb = self._run_t0 = time.monotonic()
        while not self._stop.is_set() and (end is None or time.monotonic() < end):
            for _ in range(200):
                msg = self.conn.recv_msg()
                if msg is None:
                    break
                if msg.get_type() == "BAD_DATA":
                    continue
                if self._rng.random() < self.cfg.drop_rate:
                    self.dropped += 1
                    continue
                self.received[msg.get_type()] = self.received.get(msg.get_type(), 0) + 1
                self._handle(msg)
            now = time.monotonic()
            self._physics((now - last) * self.cfg.time_scale)
            last = now
            if now >= next_hb:
                self._send(self._heartbeat())
                next_hb = now + 1.0 / self.cfg.heartbeat_hz
            for msg_id, due in self._streams.items():
                if now >= due[1]:
                    self._send(self._stream_msg(msg_id))
                    due[1] = now + due[0]
            self._upload_timeouts(now)
            self.conn.select(TICK_S)

    # -- sending --------------------------------------------------------------------------------
    def _send(self, msg) -> None:
        if self._rng.random() < self.cfg.drop_rate:
            self.dropped += 1
            return
        self.sent += 1
        self.conn.mav.send(msg)

    def _custom_mode(self) -> int:
        if self.cfg.autopilot == "px4":
            main, sub = PX4_MODES[self.mode]
            return (main << 16) | (sub << 24)
        return COPTER_MODES[self.mode]

    def _heartbeat(self):
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        ap = mav.MAV_AUTOPILOT_PX4 if self.cfg.autopilot == "px4" else mav.MAV_AUTOPILOT_ARDUPILOTMEGA
        status = mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY
        return self.conn.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, ap, base, self._custom_mode(), status)

    def _stream_msg(self, msg_id: int):
        m = self.conn.mav
        pct = int(round(self.battery_pct))
        if msg_id == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            boot_ms = int(self._sim_t * 1000)
            if not self.position_valid:
                return m.global_position_int_encode(boot_ms, 0, 0, 0, 0, 0, 0, 0, 65535)
            lat, lon, alt = self.latlon()
            return m.global_position_int_encode(boot_ms, int(lat * 1e7), int(lon * 1e7), int(alt * 1000),
                                                int(self.u * 1000), 0, 0, 0, 65535)
        if msg_id == mav.MAVLINK_MSG_ID_SYS_STATUS:
            pre = mav.MAV_SYS_STATUS_PREARM_CHECK
            return m.sys_status_encode(pre, pre, pre if self.ready_to_arm else 0, 0, int(10500 + 21 * pct), -1, pct,
                                       0, 0, 0, 0, 0, 0)
        if msg_id == mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
            return m.ekf_status_report_encode(EKF_POSITION if self.ready_to_arm else EKF_NO_POSITION,
                                              0.1, 0.1, 0.1, 0.1, 0.1)
        if msg_id == mav.MAVLINK_MSG_ID_BATTERY_STATUS:
            cells = [int(10500 + 21 * pct)] + [65535] * 9
            return m.battery_status_encode(0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO,
                                           32767, cells, -1, -1, -1, pct)
        return m.mission_current_encode(self.current, len(self.mission))

    def _ack(self, command: int, result: int, msg) -> None:
        self._send(self.conn.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _mission_ack(self, result: int, msg) -> None:
        self._send(self.conn.mav.mission_ack_encode(msg.get_srcSystem(), msg.get_srcComponent(), result,
                                                    mav.MAV_MISSION_TYPE_MISSION))

    def _set_current(self, seq: int) -> None:
        self.current, self._hold_end, self._complete = seq, None, False
        self._send(self.conn.mav.mission_current_encode(seq, len(self.mission)))

    # -- handling -------------------------------------------------------------------------------
    def _for_me(self, msg) -> bool:
        return getattr(msg, "target_system", self.cfg.system_id) in (0, self.cfg.system_id)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if not self._for_me(msg):
            return
        if kind == "COMMAND_LONG":
            self._ack(msg.command, self._command(msg), msg)
        elif kind in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT") \
                and msg.mission_type == mav.MAV_MISSION_TYPE_FENCE:
            self._fence_message(msg)
        elif kind in ("PARAM_REQUEST_READ", "PARAM_SET"):
            self._param(msg)
        elif kind == "MISSION_COUNT" and msg.mission_type == mav.MAV_MISSION_TYPE_MISSION:
            self._mission_count(msg)
        elif kind == "MISSION_ITEM_INT" and msg.mission_type == mav.MAV_MISSION_TYPE_MISSION:
            self._mission_item(msg)
        elif kind == "MISSION_ACK":
            self._upload = None  # the GCS cancelled, or a download ended
        elif kind == "MISSION_REQUEST_LIST" and msg.mission_type == mav.MAV_MISSION_TYPE_MISSION:
            self._send(self.conn.mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(),
                                                          len(self.mission), mav.MAV_MISSION_TYPE_MISSION))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and 0 <= msg.seq < len(self.mission):
            it = self.mission[msg.seq]
            self._send(self.conn.mav.mission_item_int_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), it.seq, it.frame, it.command, 0, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mav.MAV_MISSION_TYPE_MISSION))
        elif kind == "MISSION_SET_CURRENT" and 0 <= msg.seq < len(self.mission):
            self._set_current(msg.seq)

    def _fence_message(self, msg) -> None:
        """The fence by the mission protocol: stored once all items arrived, read back as stored."""
        kind, m, to = msg.get_type(), self.conn.mav, (msg.get_srcSystem(), msg.get_srcComponent())
        fence_t = mav.MAV_MISSION_TYPE_FENCE
        request = m.mission_request_encode if self._legacy else m.mission_request_int_encode
        up = self._fence_upload
        if kind == "MISSION_COUNT":
            self._fence_upload = {"count": msg.count, "items": []}
            if msg.count == 0:
                self.fence, self._fence_upload = [], None
                self._send(m.mission_ack_encode(*to, mav.MAV_MISSION_ACCEPTED, fence_t))
            else:
                self._send(request(*to, 0, fence_t))
        elif kind == "MISSION_ITEM_INT" and up is not None:
            if msg.seq == len(up["items"]):
                up["items"].append(msg)
            if len(up["items"]) == up["count"]:
                self.fence, self._fence_upload = up["items"], None
                self._send(m.mission_ack_encode(*to, mav.MAV_MISSION_ACCEPTED, fence_t))
            else:  # the next item (again, when this one came twice: our request was lost)
                self._send(request(*to, len(up["items"]), fence_t))
        elif kind == "MISSION_REQUEST_LIST":
            self._send(m.mission_count_encode(*to, len(self.fence), fence_t))
        elif kind == "MISSION_REQUEST_INT" and 0 <= msg.seq < len(self.fence):
            it = self.fence[msg.seq]
            self._send(m.mission_item_int_encode(*to, it.seq, it.frame, it.command, 0, it.autocontinue, it.param1,
                                                 it.param2, it.param3, it.param4, it.x, it.y, it.z, fence_t))

    def _param(self, msg) -> None:
        """PARAM_VALUE of the parameter read or set (PARAM_SET creates it)."""
        name = msg.param_id
        if msg.get_type() == "PARAM_SET" and name not in self.cfg.read_only_params:
            self.params[name] = float(msg.param_value)
        if name in self.params:
            names = list(self.params)
            self._send(self.conn.mav.param_value_encode(name.encode(), self.params[name], mav.MAV_PARAM_TYPE_REAL32,
                                                        len(names), names.index(name)))

    def _set_mode(self, name: str | None) -> int:
        if name is None:
            return mav.MAV_RESULT_FAILED
        if name in NEEDS_POSITION and not self.position_valid:
            return mav.MAV_RESULT_FAILED
        if name == "AUTO" and not self.mission:
            return mav.MAV_RESULT_FAILED
        if name in self.cfg.deny_modes:
            return mav.MAV_RESULT_DENIED
        if name != self.mode:
            self.modes.append(name)
        self.mode, self._hold_end = name, None
        if name == "AUTO" and self.current < self._first_item:
            self._set_current(self._first_item)
        if name == "GUIDED" and time.monotonic() - self._t0 < self.cfg.gps_fix_delay_s + self.cfg.ekf_settle_s:
            self._guided_revert_at = time.monotonic() + 0.1
        return mav.MAV_RESULT_ACCEPTED

    def _mode_from_command(self, msg) -> str | None:
        if self.cfg.autopilot == "px4":
            wanted = (int(msg.param2), int(msg.param3))
            return next((k for k, v in PX4_MODES.items() if v == wanted), None)
        return next((k for k, v in COPTER_MODES.items() if v == int(msg.param2)), None)

    def _command(self, msg) -> int:
        c = msg.command
        if c == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id, interval_us = int(msg.param1), msg.param2
            if msg_id not in STREAMABLE:
                return mav.MAV_RESULT_FAILED
            if interval_us < 0:
                self._streams.pop(msg_id, None)
            else:
                self._streams[msg_id] = [1.0 if interval_us == 0 else interval_us * 1e-6, 0.0]
            return mav.MAV_RESULT_ACCEPTED
        if c == mav.MAV_CMD_DO_SET_MODE:
            return self._set_mode(self._mode_from_command(msg))
        if c == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm(msg.param1 >= 0.5, int(msg.param2) == 21196)
        if c == mav.MAV_CMD_MISSION_START:
            if not self.armed or len(self.mission) <= self._first_item:
                return mav.MAV_RESULT_FAILED
            return self._set_mode("AUTO")
        if c == mav.MAV_CMD_DO_SET_MISSION_CURRENT:
            if not 0 <= int(msg.param1) < len(self.mission):
                return mav.MAV_RESULT_FAILED
            self._set_current(int(msg.param1))
            return mav.MAV_RESULT_ACCEPTED
        if c == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self._set_mode("RTL")
        return mav.MAV_RESULT_UNSUPPORTED

    def _arm(self, arm: bool, force: bool) -> int:
        if not arm:
            if self.u > 0.05 and not force:
                return mav.MAV_RESULT_FAILED
            self.armed = False
            return mav.MAV_RESULT_ACCEPTED
        if self.cfg.deny_arming:
            return mav.MAV_RESULT_DENIED
        if not self.ready_to_arm:
            self.arm_refusals += 1
            self._send(self.conn.mav.statustext_encode(mav.MAV_SEVERITY_CRITICAL, b"PreArm: Need Position Estimate"))
            return mav.MAV_RESULT_FAILED
        if self.cfg.autopilot == "ardupilot" and self.mode == "AUTO":
            return mav.MAV_RESULT_FAILED  # mode not armable
        self.armed = True
        return mav.MAV_RESULT_ACCEPTED

    # -- mission upload (vehicle side) -------------------------------------------------------------
    def _request(self, seq: int) -> None:
        up = self._upload
        m = self.conn.mav
        enc = m.mission_request_encode if self._legacy else m.mission_request_int_encode
        self._send(enc(up["sys"], up["comp"], seq, mav.MAV_MISSION_TYPE_MISSION))
        up["last"] = time.monotonic()

    def _mission_count(self, msg) -> None:
        if self.cfg.mission_result != mav.MAV_MISSION_ACCEPTED:
            self._mission_ack(self.cfg.mission_result, msg)
            return
        if msg.count == 0:
            self.mission = []
            self._mission_ack(mav.MAV_MISSION_ACCEPTED, msg)
            return
        self._upload = {"count": msg.count, "items": [], "sys": msg.get_srcSystem(),
                        "comp": msg.get_srcComponent(), "tries": 0, "last": 0.0}
        self._request(0)

    def _mission_item(self, msg) -> None:
        up = self._upload
        if up is None:
            if self._last_upload_count and msg.seq == self._last_upload_count - 1:
                self._mission_ack(mav.MAV_MISSION_ACCEPTED, msg)  # our ACK was lost
            return
        if msg.seq != len(up["items"]):
            self._mission_ack(mav.MAV_MISSION_INVALID_SEQUENCE, msg)
            return
        up["items"].append(msg)
        up["tries"] = 0
        self._store_item(msg)
        if len(up["items"]) < up["count"]:
            self._request(len(up["items"]))
            return
        del self.mission[up["count"]:]
        self._upload, self._last_upload_count = None, up["count"]
        self._mission_ack(mav.MAV_MISSION_ACCEPTED, msg)
        if self.current >= len(self.mission):
            self._set_current(len(self.mission) - 1)

    def _store_item(self, msg) -> None:
        """Write one received item in place, as ArduPilot does (home kept at 0, holds as whole s)."""
        item = msg
        if self.cfg.autopilot == "ardupilot":
            if msg.seq == 0:
                lat, lon, alt = self.cfg.home_lat, self.cfg.home_lon, self.cfg.home_alt
                item = self.conn.mav.mission_item_int_encode(0, 0, 0, mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_NAV_WAYPOINT,
                                                             0, 1, 0, 0, 0, 0, int(lat * 1e7), int(lon * 1e7), alt, 0)
            elif msg.command == mav.MAV_CMD_NAV_WAYPOINT:
                item.param1 = float(min(65535, int(msg.param1)))
        if msg.seq < len(self.mission):
            self.mission[msg.seq] = item
            if msg.seq == self.current and self.mode == "AUTO":
                self._hold_end = None  # "Auto mission changed, restarted command"
        else:
            self.mission.append(item)

    def _upload_timeouts(self, now: float) -> None:
        up = self._upload
        if up is None or now - up["last"] < self.cfg.item_timeout_s:
            return
        up["tries"] += 1
        if up["tries"] > self.cfg.item_retries:
            self._upload = None
            return
        self._request(len(up["items"]))

    # -- flight -----------------------------------------------------------------------------------
    def _target_en(self, item) -> tuple[float, float]:
        e, n, _ = pymap3d.geodetic2enu(item.x * 1e-7, item.y * 1e-7, self.cfg.home_alt,
                                       self.cfg.home_lat, self.cfg.home_lon, self.cfg.home_alt)
        return float(e), float(n)

    def _move_to(self, e: float, n: float, u: float, dt: float) -> bool:
        """Fly straight towards (e, n, u) for ``dt`` s; True once there."""
        de, dn, du = e - self.e, n - self.n, u - self.u
        horiz = math.hypot(de, dn)
        t_needed = max(horiz / self.cfg.speed_mps, abs(du) / (self.cfg.climb_mps if du > 0 else self.cfg.descent_mps))
        if t_needed <= dt:
            self.e, self.n, self.u = e, n, u
            return True
        f = dt / t_needed
        self.e, self.n, self.u = self.e + de * f, self.n + dn * f, self.u + du * f
        return False

    def _touchdown(self) -> None:
        self.u = 0.0
        if self._disarm_at is None:
            self._disarm_at = self._sim_t + self.cfg.disarm_delay_s

    def _disarm_after_touchdown(self) -> None:
        """ArduCopter: MISSION_CURRENT back to 1 first, then the HEARTBEAT shows disarmed."""
        self._disarm_at = None
        if self.mode == "AUTO" and len(self.mission) > self._first_item:
            self._set_current(self._first_item)
        self.armed = False

    def _item_done(self) -> None:
        self.reached.append(self.current)
        self._send(self.conn.mav.mission_item_reached_encode(self.current))
        if self.current + 1 < len(self.mission):
            self._set_current(self.current + 1)
        else:
            self._complete = True

    def _physics(self, dt: float) -> None:
        self._sim_t += dt
        if self._guided_revert_at is not None and time.monotonic() >= self._guided_revert_at:
            self._guided_revert_at = None
            if self.mode == "GUIDED":
                self.mode = "STABILIZE"
        if not self.armed:
            self.battery_pct = min(100.0, self.battery_pct + self.cfg.charge_pct_s * dt)
            return
        if self._disarm_at is not None:
            if self._sim_t >= self._disarm_at:
                self._disarm_after_touchdown()
            return
        self.battery_pct = max(0.0, self.battery_pct - self.cfg.battery_drain_pct_s * dt)
        if self.mode == "AUTO":
            self._fly_mission(dt)
        elif self.mode == "RTL":
            if math.hypot(self.e, self.n) > 0.01:
                if self.u < self.cfg.rtl_alt_m - 0.01:
                    self._move_to(self.e, self.n, self.cfg.rtl_alt_m, dt)
                else:
                    self._move_to(0.0, 0.0, self.u, dt)
            elif self._move_to(0.0, 0.0, 0.0, dt):
                self._touchdown()
        elif self.mode == "LAND" and self._move_to(self.e, self.n, 0.0, dt):
            self._touchdown()

    def _fly_mission(self, dt: float) -> None:
        if self._complete or self.current >= len(self.mission):
            return
        item = self.mission[self.current]
        if item.command == mav.MAV_CMD_NAV_TAKEOFF:
            if self._move_to(self.e, self.n, item.z, dt):
                self._item_done()
        elif item.command == mav.MAV_CMD_NAV_WAYPOINT:
            e, n = self._target_en(item)
            if self._hold_end is None and self._move_to(e, n, item.z, dt):
                self._hold_end, self._hover_start = self._sim_t + item.param1, self._sim_t
            if self._hold_end is not None and self._sim_t >= self._hold_end:
                self.hovers.append((self.current, self._hover_start, self._sim_t))
                self._item_done()
        elif item.command == mav.MAV_CMD_NAV_LAND:
            e, n = self._target_en(item)
            there = math.hypot(e - self.e, n - self.n) < 0.01
            if there and self._move_to(e, n, 0.0, dt):
                self._touchdown()
                self._complete = True  # no MISSION_ITEM_REACHED for NAV_LAND
            elif not there:
                self._move_to(e, n, self.u, dt)
        else:
            self._item_done()


def main(argv: list[str] | None = None) -> None:
    """Command line: run one emulated vehicle until interrupted (or ``--duration``)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--connection", required=True, help="e.g. udpout:127.0.0.1:14550 or udpin:127.0.0.1:14551")
    p.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot")
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument("--home", type=float, nargs=3, metavar=("LAT", "LON", "ALT"))
    p.add_argument("--speed", type=float, default=10.0)
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--gps-delay", type=float, default=0.5)
    p.add_argument("--drop-rate", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--signing-env", metavar="VAR", help="environment variable holding the signing secret")
    p.add_argument("--nack-mission", action="store_true", help="answer uploads with MAV_MISSION_NO_SPACE")
    p.add_argument("--deny-arming", action="store_true")
    p.add_argument("--legacy-requests", action="store_true", default=None,
                   help="MISSION_REQUEST instead of _INT (default: as the autopilot does)")
    p.add_argument("--duration", type=float, help="exit after this many seconds")
    a = p.parse_args(argv)
    cfg = EmulatorConfig(
        connection=a.connection, autopilot=a.autopilot, system_id=a.sysid, speed_mps=a.speed,
        time_scale=a.time_scale, gps_fix_delay_s=a.gps_delay, drop_rate=a.drop_rate, seed=a.seed,
        signing_key=SigningKey.from_secret(os.environ[a.signing_env]) if a.signing_env else None,
        mission_result=mav.MAV_MISSION_NO_SPACE if a.nack_mission else mav.MAV_MISSION_ACCEPTED,
        deny_arming=a.deny_arming, legacy_requests=a.legacy_requests)
    if a.home:
        cfg.home_lat, cfg.home_lon, cfg.home_alt = a.home
    emu = VehicleEmulator(cfg)
    try:
        emu.run(a.duration)
    except KeyboardInterrupt:
        pass
    finally:
        emu.conn.close()


if __name__ == "__main__":
    main()
