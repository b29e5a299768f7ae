"""MAVLink backend: flies a :class:`FlightRoute` on ArduPilot/PX4 (SITL or real) via pymavlink.

A worker thread owns the link and runs the slow exchanges in order: connect, request the
streams, upload the mission (and, in flight, set the current item), the start sequence and
return-to-dock. :meth:`MavlinkBackend.step` never blocks: it reads the telemetry snapshot.

Start sequence, ArduCopter: wait for a valid position, GUIDED (confirmed by HEARTBEAT, as it
may fall back to STABILIZE right after boot), arm, MAV_CMD_MISSION_START (ArduCopter switches
to AUTO itself). PX4: wait for a position, arm, MAV_CMD_DO_SET_MODE AUTO.MISSION. Refusals
that may clear (FAILED, TEMPORARILY_REJECTED, no ACK) are retried until ``arm_timeout_s``; others
(DENIED, UNSUPPORTED, ...) fail at once. Any error puts the vehicle in FAILED, ``detail``
naming the MAV_RESULT or MAV_MISSION_RESULT. No HEARTBEAT for ``heartbeat_timeout_s`` -> LOST
(while it lasts). Link health uses the wall clock; ``now`` is not needed by this backend.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Callable

import pymap3d

from ..mavlink import mavutil
from ..mavlink.link import DEFAULT_STREAMS, MavLink
from ..mavlink.mission import AUTOPILOTS, MissionPlan, build_mission
from ..mavlink.protocol import CommandError, MissionUploadError, send_command, set_current_item, upload_mission
from ..mavlink.signing import SigningKey
from .base import FlightRoute, VehicleState, VehicleStatus

mav = mavutil.mavlink

#: Results worth retrying until the deadline (None: no COMMAND_ACK at all).
RETRYABLE = {None, mav.MAV_RESULT_FAILED, mav.MAV_RESULT_TEMPORARILY_REJECTED}
COPTER_GUIDED, COPTER_AUTO = 4, 3
PX4_AUTO, PX4_MISSION = 4, 4
#: Within this horizontal distance (m) of its waypoint a vehicle counts as hovering there.
AT_WAYPOINT_M = 3.0


class MavlinkBackend:
    """:class:`~.base.VehicleBackend` over a MAVLink connection string (see ``mavutil.mavlink_connection``)."""

    def __init__(self, uav_id: str, connection: str, target_system: int = 1, target_component: int = 1,
                 autopilot: str = "ardupilot", signing_key: str | bytes | None = None,
                 heartbeat_timeout_s: float = 3.0, connect_timeout_s: float = 60.0,
                 position_timeout_s: float = 120.0, arm_timeout_s: float = 60.0,
                 command_timeout_s: float = 1.0, command_retries: int = 3,
                 mission_timeout_s: float = 1.5, mission_retries: int = 5,
                 battery_endurance_s: float = 1200.0, stream_rates: dict[int, float] | None = None):
        if autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {AUTOPILOTS}, not {autopilot!r}")
        self.uav_id, self.connection, self.autopilot = uav_id, connection, autopilot
        self.target_system, self.target_component = target_system, target_component
        self._key = SigningKey.from_secret(signing_key) if signing_key else None  # "" = off
        self.heartbeat_timeout_s, self.connect_timeout_s = heartbeat_timeout_s, connect_timeout_s
        self.position_timeout_s, self.arm_timeout_s = position_timeout_s, arm_timeout_s
        self._cmd_kw = {"timeout": command_timeout_s, "retries": command_retries}
        self._mission_kw = {"timeout": mission_timeout_s, "retries": mission_retries}
        self.battery_endurance_s = battery_endurance_s
        self.stream_rates = DEFAULT_STREAMS if stream_rates is None else stream_rates
        self.link: MavLink | None = None
        self._lock = threading.Lock()
        self._jobs: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._plan: MissionPlan | None = None  # the plan on the vehicle
        self._reached_offset = 0  # telemetry.reached entries before the plan went up
        self._done: set[int] = set()  # waypoint indices of the plan completed
        self._collected: list[int] = []
        self._missed: dict[int, str] = {}
        self._started = self._flying = self._returning = self._landed = self._switching = False
        self._failed = ""
        self._thread = threading.Thread(target=self._work, name=f"mavlink-backend-{uav_id}", daemon=True)
        self._thread.start()

    # -- VehicleBackend -------------------------------------------------------------------------
    def load_route(self, route: FlightRoute, now: float) -> None:
        """Upload ``route`` as the mission; in flight, continue at its first waypoint."""
        self._jobs.put((self._upload, build_mission(route, self.autopilot)))

    def start(self, now: float) -> None:
        """Take off and fly the loaded mission."""
        with self._lock:
            self._started = True
        self._jobs.put((self._start_sequence, None))

    def return_to_dock(self, now: float, reason: str) -> None:
        """Give up the rest of the route (its sensors are missed for ``reason``) and RTL."""
        with self._lock:
            self._returning = True
            for sid in self._pending_sensors():
                self._missed.setdefault(sid, reason)
        self._jobs.put((self._rtl, None))

    def step(self, now: float) -> VehicleStatus:
        """The status from the latest telemetry (non-blocking)."""
        link = self.link
        tel = link.telemetry() if link is not None else None
        with self._lock:
            plan = self._plan
            state, detail = self._state(tel)
            if tel is not None and plan is not None and self._flying and not self._switching:
                self._update_done(tel, plan)
            missed = dict(self._missed)
            if state in (VehicleState.LANDED, VehicleState.FAILED, VehicleState.LOST):
                # LOST's detail counts the seconds: the reason must not change at every step
                reason = (f"link lost: no HEARTBEAT for over {self.heartbeat_timeout_s:g} s"
                          if state == VehicleState.LOST else detail or state.name.lower())
                for sid in self._pending_sensors():
                    missed.setdefault(sid, reason)
                if state != VehicleState.LOST:
                    self._missed = dict(missed)
            collected = list(self._collected)
        x = y = z = lat = lon = 0.0
        pct = 100.0
        wp = -1
        if tel is not None:
            lat, lon, z = tel.lat, tel.lon, tel.rel_alt
            pct = 100.0 if tel.battery_pct is None else tel.battery_pct
            if plan is not None:
                r = plan.route
                if tel.position_valid:
                    e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, r.dock_lat, r.dock_lon, 0.0)
                    x, y = r.dock_x + float(e), r.dock_y + float(n)
                else:
                    x, y, lat, lon = r.dock_x, r.dock_y, r.dock_lat, r.dock_lon
                if self._flying:
                    wp = plan.waypoint_index(tel.mission_current)
                    if state == VehicleState.EN_ROUTE and wp >= 0:
                        w = r.waypoints[wp]
                        if math.hypot(w.x - x, w.y - y) <= AT_WAYPOINT_M:
                            state = VehicleState.COLLECTING
        return VehicleStatus(self.uav_id, state, x, y, z, lat, lon, pct / 100.0 * self.battery_endurance_s, pct,
                             wp, collected, missed, detail,
                             plan_id=plan.route.plan_id if plan is not None else None)  # the mission on board

    def close(self) -> None:
        """Stop the worker and close the link."""
        self._stop.set()
        self._jobs.put((None, None))
        self._thread.join(timeout=5.0)
        if self.link is not None:
            self.link.close()

    # -- status ---------------------------------------------------------------------------------
    def _state(self, tel) -> tuple[VehicleState, str]:
        if self._failed:
            return VehicleState.FAILED, self._failed
        if tel is None or tel.heartbeat_time is None:
            return VehicleState.IDLE, "waiting for the vehicle's HEARTBEAT"
        age = time.monotonic() - tel.heartbeat_time
        if age > self.heartbeat_timeout_s:
            return VehicleState.LOST, f"link lost: no HEARTBEAT for {age:.1f} s"
        if not self._started:
            return VehicleState.IDLE, ""
        if tel.armed:
            self._flying = True
        elif self._flying:
            self._landed = True
        if self._landed:
            return VehicleState.LANDED, ""
        if not self._flying or self._plan is None:
            return VehicleState.TAKING_OFF, ""
        if self._returning:
            return VehicleState.RETURNING, ""
        seq = tel.mission_current
        if seq <= self._plan.takeoff_seq:
            return VehicleState.TAKING_OFF, ""
        if self._plan.waypoint_index(seq) >= 0:
            return VehicleState.EN_ROUTE, ""
        return VehicleState.RETURNING, ""

    def _update_done(self, tel, plan: MissionPlan) -> None:
        """Waypoints completed: MISSION_ITEM_REACHED, or MISSION_CURRENT already past them."""
        reached = set(tel.reached[self._reached_offset:])
        for i, seq in enumerate(plan.waypoint_seqs):
            if i not in self._done and (seq in reached or tel.mission_current > seq):
                self._done.add(i)
                for sid in plan.route.waypoints[i].sensor_ids:
                    if sid not in self._collected and sid not in self._missed:
                        self._collected.append(sid)

    def _pending_sensors(self) -> list[int]:
        if self._plan is None:
            return []
        return [sid for i, w in enumerate(self._plan.route.waypoints) if i not in self._done
                for sid in w.sensor_ids if sid not in self._collected]

    # -- worker ---------------------------------------------------------------------------------
    def _work(self) -> None:
        try:
            self._connect()
        except Exception as exc:  # noqa: BLE001 - any connection problem is reported, not raised
            self._fail(f"connect {self.connection}: {exc}")
            return
        while not self._stop.is_set():
            fn, arg = self._jobs.get()
            if fn is None or self._stop.is_set():
                return
            try:
                fn(arg)
            except (CommandError, MissionUploadError, TimeoutError) as exc:
                self._fail(str(exc))
                return
            except Exception as exc:  # noqa: BLE001 - the worker reports, never dies silently
                self._fail(f"{type(exc).__name__}: {exc}")
                return

    def _fail(self, detail: str) -> None:
        with self._lock:
            self._failed = detail

    def _connect(self) -> None:
        deadline = time.monotonic() + self.connect_timeout_s
        while self.link is None:
            try:
                self.link = MavLink(self.connection, self.target_system, self.target_component, signing_key=self._key)
            except OSError:
                if time.monotonic() > deadline or self._stop.is_set():
                    raise
                time.sleep(1.0)
        if not self.link.wait_heartbeat(max(0.0, deadline - time.monotonic())):
            raise TimeoutError(f"no HEARTBEAT from system {self.target_system} in {self.connect_timeout_s:g} s")
        self.link.request_streams(self.stream_rates, **self._cmd_kw)

    def _upload(self, plan: MissionPlan) -> None:
        link = self.link
        with self._lock:
            in_flight = self._flying and not self._landed
            self._switching = True  # MISSION_CURRENT may number items of either plan meanwhile
        reached_before = len(link.telemetry().reached)
        upload_mission(link, plan.items, **self._mission_kw)
        if in_flight:
            first = plan.waypoint_seqs[0] if plan.waypoint_seqs else plan.land_seq
            set_current_item(link, first, **self._cmd_kw)
            deadline = time.monotonic() + 3.0
            while link.telemetry().mission_current != first and time.monotonic() < deadline:
                time.sleep(0.02)
        with self._lock:
            self._plan, self._reached_offset, self._done = plan, reached_before, set()
            self._switching = False

    def _command_until(self, command: int, params: tuple, done: Callable[[], bool], deadline: float) -> None:
        """Send ``command`` until ``done()`` holds (seen in a HEARTBEAT); retry :data:`RETRYABLE` until ``deadline``."""
        while True:
            if done():
                return
            try:
                send_command(self.link, command, params, **self._cmd_kw)
            except CommandError as exc:
                if exc.result not in RETRYABLE or time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
                continue
            acked = time.monotonic()
            while time.monotonic() < acked + 2.5 and not self._stop.is_set():
                tel = self.link.telemetry()
                if tel.heartbeat_time is not None and tel.heartbeat_time > acked and not done():
                    break
                if done():
                    return
                time.sleep(0.05)
            if time.monotonic() > deadline or self._stop.is_set():
                raise TimeoutError(f"{mav.enums['MAV_CMD'][command].name} accepted but not in effect")

    def _wait_position(self) -> None:
        deadline = time.monotonic() + self.position_timeout_s
        next_request = time.monotonic() + 3.0
        while not self.link.telemetry().position_valid:
            if time.monotonic() > deadline or self._stop.is_set():
                raise TimeoutError(f"no valid position in {self.position_timeout_s:g} s")
            if time.monotonic() > next_request:  # the vehicle may have rebooted and forgotten the streams
                self.link.request_streams(self.stream_rates, **self._cmd_kw)
                next_request = time.monotonic() + 3.0
            time.sleep(0.05)

    def _start_sequence(self, _arg) -> None:
        if self._plan is None:
            raise RuntimeError("start before a route was loaded")
        self._wait_position()
        deadline = time.monotonic() + self.arm_timeout_s
        tel = self.link.telemetry
        armed = (mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), lambda: tel().armed)
        if self.autopilot == "ardupilot":
            while not tel().armed:
                self._command_until(mav.MAV_CMD_DO_SET_MODE, (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, COPTER_GUIDED),
                                    lambda: tel().custom_mode == COPTER_GUIDED, deadline)
                try:
                    self._command_until(*armed, deadline)
                except (CommandError, TimeoutError):
                    if tel().custom_mode == COPTER_GUIDED or time.monotonic() > deadline:
                        raise  # refused for another reason than GUIDED falling back
            self._command_until(mav.MAV_CMD_MISSION_START, (0, 0), lambda: tel().custom_mode == COPTER_AUTO, deadline)
        else:
            self._command_until(*armed, deadline)
            mission_mode = (PX4_MISSION << 24) | (PX4_AUTO << 16)
            self._command_until(mav.MAV_CMD_DO_SET_MODE,
                                (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_AUTO, PX4_MISSION),
                                lambda: tel().custom_mode == mission_mode, deadline)
        with self._lock:
            self._flying = True

    def _rtl(self, _arg) -> None:
        with self._lock:
            airborne = self._flying and not self._landed
        if airborne:
            send_command(self.link, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, (), **self._cmd_kw)
