"""MAVLink backend: flies a :class:`FlightRoute` on ArduPilot/PX4 (SITL or real) via pymavlink.

A worker thread owns the link and runs the slow exchanges in order: connect, request the
streams, upload the mission (and, in flight, set the current item), the start sequence and
return-to-dock. :meth:`MavlinkBackend.step` never blocks: it reads the telemetry snapshot.

Start sequence, ArduCopter: wait until the vehicle says it can arm (SYS_STATUS pre-arm bit
healthy and EKF_STATUS_REPORT with an absolute position: on SITL ~30 s after a position first
appears), GUIDED (confirmed by HEARTBEAT, as it may fall back to STABILIZE right after boot),
arm, MAV_CMD_MISSION_START (ArduCopter switches to AUTO itself). PX4: the same wait, arm,
MAV_CMD_DO_SET_MODE AUTO.MISSION. Refusals that may clear (FAILED, TEMPORARILY_REJECTED, no
ACK) are retried every ``retry_period_s`` until ``arm_timeout_s``; others (DENIED, UNSUPPORTED,
...) fail at once. Any refusal puts the vehicle in FAILED, ``detail`` naming the MAV_RESULT or
MAV_MISSION_RESULT.

Every upload is read back (mission download) and compared with the plan; a difference is a
failure. With an ``airspace`` (geofence, no-fly zones) the vehicle first gets it as its fence
(mission type FENCE, read back the same way) and ArduCopter is made to enforce it (FENCE_ENABLE,
the polygon bit of FENCE_TYPE, FENCE_ACTION RTL); PX4 enforces an uploaded fence by its GF_ACTION.
A re-plan in flight never leaves the vehicle on a half-written or finished mission: the vehicle
first holds where it is (GUIDED; PX4 AUTO.LOITER), the new mission goes up and is
verified, the current item is set to the new first waypoint, then AUTO resumes there. (While
AUTO flies, ArduCopter restarts each replaced item as it arrives and, if the running item ends
mid-upload, ends the mission and loiters.)

States follow the vehicle: IDLE until it is armed, TAKING_OFF until the take-off item is done,
never back to TAKING_OFF afterwards (ArduCopter resets MISSION_CURRENT to 1 at touchdown before
its HEARTBEAT shows it disarmed), LANDED once disarmed after flying. No HEARTBEAT for
``heartbeat_timeout_s`` -> LOST (at any point, also while a command or an upload runs; the job
resumes when the link is back); none ever within ``connect_timeout_s`` -> LOST. Link health uses
the wall clock; ``now`` is not needed by this backend. Battery seconds: :mod:`.battery`.

Turnaround (a campaign's next sortie): a vehicle that landed reports LANDED, and once the next
sortie's route is given, IDLE with ``detail`` "turnaround: ..." until it is ready again: its
battery back at ``turnaround_battery_pct`` (a charging pad), or it went away and came back (a
battery swap power-cycles the autopilot: after more than ``heartbeat_timeout_s`` without HEARTBEAT
its streams are asked for anew, and its boot time going backwards tells a new boot from a mere
dropout of the link), or the operator confirmed the swap (:meth:`MavlinkBackend.confirm_swap`);
and it says it can arm (its EKF aligned again). On the dock a silent link is a turnaround, not LOST. Then the route is uploaded, verified
and flown as the first one was; not ready within ``turnaround_timeout_s`` of the route -> FAILED,
"not ready after turnaround: ...", the route's sensors missed for that reason. Each sortie's
statuses count their own reads (``sortie`` numbers them).

Reads as they happened: a waypoint's sensors count read when the vehicle says the waypoint is
done (MISSION_ITEM_REACHED, sent after the hold; else MISSION_CURRENT past it), at the vehicle's
time then (``time_boot_ms`` of the latest message before it in the stream) mapped to the node
clock (:mod:`.vehicle_clock`): :attr:`MavlinkBackend.reads` gives each read's end, its hover (the
hold on board, ending there) and its bytes (the sensor's data as ``/fleet/network`` last said;
unknown before, the proxy's sizes then).

A proxy restarted mid-mission re-attaches: when the vehicle is already armed and its mission
(downloaded) equals the route's, nothing is uploaded and flight continues from MISSION_CURRENT.

A proxy that stalled (its companion computer frozen: the autopilot flew AUTO on meanwhile) calls
:meth:`MavlinkBackend.hold`: the vehicle holds where it is (ArduCopter BRAKE, PX4 AUTO.LOITER), and
the waypoints it passed while the proxy could not read, up to the hold, are not reads (missed,
:data:`STALL_REASON`). A new route ends the hold by the swap above; :meth:`MavlinkBackend.resume`
ends it without one (AUTO again, at MISSION_CURRENT).
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Callable, Sequence

import pymap3d

from ..mavlink import mavutil
from ..core.airspace import Airspace
from ..core.vehicle import FlightRoute, VehicleState, VehicleStatus
from ..mavlink.fence import build_fence, fence_differences, fence_params
from ..mavlink.link import DEFAULT_STREAMS, MavLink
from ..mavlink.mission import AUTOPILOTS, MissionPlan, build_mission, mission_differences
from ..mavlink.protocol import (
    CommandError,
    MissionDownloadError,
    MissionUploadError,
    ParamError,
    download_mission,
    get_param,
    send_command,
    set_current_item,
    set_param,
    upload_mission,
)
from ..mavlink.signing import SigningKey
from .battery import BatteryEstimate
from .outcomes import Read
from .sensor_field import SimulatedSensor
from .vehicle_clock import VehicleClock

mav = mavutil.mavlink

#: Results worth retrying until the deadline (None: no COMMAND_ACK at all).
RETRYABLE = {None, mav.MAV_RESULT_FAILED, mav.MAV_RESULT_TEMPORARILY_REJECTED}
COPTER_GUIDED, COPTER_AUTO, COPTER_BRAKE = 4, 3, 17
PX4_AUTO, PX4_LOITER, PX4_MISSION = 4, 3, 4
#: Within this horizontal distance (m) of its waypoint a vehicle counts as hovering there.
AT_WAYPOINT_M = 3.0
#: Why a waypoint the vehicle passed while its proxy was stalled is not a read.
STALL_REASON = "passed while its proxy was stalled"


class MavlinkBackend:
    """:class:`~.base.VehicleBackend` over a MAVLink connection string (see ``mavutil.mavlink_connection``)."""

    def __init__(self, uav_id: str, connection: str, target_system: int = 1, target_component: int = 1,
                 autopilot: str = "ardupilot", signing_key: str | bytes | None = None,
                 heartbeat_timeout_s: float = 3.0, connect_timeout_s: float = 60.0,
                 position_timeout_s: float = 120.0, arm_timeout_s: float = 60.0,
                 command_timeout_s: float = 1.0, command_retries: int = 3,
                 mission_timeout_s: float = 1.5, mission_retries: int = 5,
                 battery_capacity_s: float = 1200.0, retry_period_s: float = 2.0,
                 stream_rates: dict[int, float] | None = None, airspace: Airspace | None = None,
                 origin: tuple[float, float, float] = (0.0, 0.0, 0.0), turnaround_battery_pct: float = 95.0,
                 turnaround_timeout_s: float = 900.0):
        if autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {AUTOPILOTS}, not {autopilot!r}")
        if not 0.0 <= turnaround_battery_pct <= 100.0 or turnaround_timeout_s <= 0:
            raise ValueError(f"need 0 <= turnaround_battery_pct <= 100 and turnaround_timeout_s > 0, not "
                             f"{turnaround_battery_pct:g} and {turnaround_timeout_s:g}")
        self.turnaround_battery_pct, self.turnaround_timeout_s = turnaround_battery_pct, turnaround_timeout_s
        self.uav_id, self.connection, self.autopilot = uav_id, connection, autopilot
        self.target_system, self.target_component = target_system, target_component
        self._key = SigningKey.from_secret(signing_key) if signing_key else None  # "" = off
        self.heartbeat_timeout_s, self.connect_timeout_s = heartbeat_timeout_s, connect_timeout_s
        self.position_timeout_s, self.arm_timeout_s = position_timeout_s, arm_timeout_s
        self._cmd_kw = {"timeout": command_timeout_s, "retries": command_retries}
        self._mission_kw = {"timeout": mission_timeout_s, "retries": mission_retries}
        self.battery = BatteryEstimate(battery_capacity_s)
        self.retry_period_s = retry_period_s
        self.stream_rates = DEFAULT_STREAMS if stream_rates is None else stream_rates
        #: the airspace as fence items (local m around ``origin`` = lat, lon, alt); none: no fence
        self.fence = build_fence(airspace, origin) if airspace is not None and not airspace.empty else ()
        self._fence_on = not self.fence  # the vehicle has and enforces the fence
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
        self._stalled = False  # after hold(): waypoints done are not reads, until resume or a new plan
        self._progress = -1  # highest mission item seen current in this plan while flying
        self._failed = ""
        self._lost = ""  # set when the vehicle never answered
        self.sortie = 0  # sorties begun after a landing (a campaign's turnarounds)
        self._next: FlightRoute | None = None  # the next sortie's route, waiting for the turnaround
        self._away = False  # on the dock, the link went silent
        self._came_back = ""  # on the dock, why the vehicle counts as swapped (a new boot)
        self._confirmed = False  # the operator confirmed a swap
        self._boot_s: float | None = None  # the vehicle's latest boot time seen
        self._reacquire = False  # the vehicle came back: ask for its streams, forget its health
        self.uploads = None  # the statuses say what was read and missed (see .outcomes) ...
        self.reads: dict[tuple[int, int], Read] = {}  # ... and reads say when: (sortie, sensor id) -> Read
        self._clock = VehicleClock()  # the vehicle's time on the node clock
        self._data_bytes: dict[int, float] = {}  # sensor id -> its data, as the network last said
        self._thread = threading.Thread(target=self._work, name=f"mavlink-backend-{uav_id}", daemon=True)
        self._thread.start()

    # -- VehicleBackend -------------------------------------------------------------------------
    def load_route(self, route: FlightRoute, now: float) -> None:
        """Upload ``route`` as the mission; in flight, continue at its first waypoint; landed, as
        the next sortie once the turnaround is over."""
        plan = build_mission(route, self.autopilot)
        with self._lock:
            next_sortie = self._landed and bool(route.waypoints)
            if next_sortie:
                self.sortie += 1
        if next_sortie:
            self._await_turnaround(route)
        self._jobs.put((self._upload, plan))

    def _await_turnaround(self, route: FlightRoute) -> None:
        """``route`` is the next sortie's, flown once the turnaround is over: nothing flown or
        read of it yet."""
        with self._lock:
            self._next = route
            self._landed = self._flying = self._returning = self._started = False
            self._done, self._collected, self._missed, self._progress = set(), [], {}, -1
        self._jobs.put((self._turnaround, time.monotonic() + self.turnaround_timeout_s))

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

    def hold(self, now: float) -> VehicleStatus:
        """Its proxy stalled: hold the vehicle where it is (ArduCopter BRAKE, PX4 AUTO.LOITER; a
        refusal is a failure naming it) until :meth:`resume` or a new route; waypoints passed
        until then are missed for :data:`STALL_REASON`. Returns the status (non-blocking)."""
        with self._lock:
            first, self._stalled = not self._stalled, True
        if first:
            self._jobs.put((self._stall_hold, None))
        return self.step(now)

    def resume(self, now: float) -> None:
        """End a :meth:`hold` without a new route: AUTO again on the mission on board."""
        with self._lock:
            stalled = self._stalled
        if stalled:
            self._jobs.put((self._stall_resume, None))

    def confirm_swap(self) -> str:
        """The operator swapped the vehicle's battery: the turnaround is over (once it can arm).
        Raises ValueError when the vehicle is not on the dock after a sortie."""
        with self._lock:
            if not (self._landed or self._next is not None):
                raise ValueError(f"{self.uav_id} is not on the dock after a sortie: no swap to confirm")
            self._confirmed = True
        return f"{self.uav_id}: battery swap confirmed"

    def update_sensor(self, sensor: SimulatedSensor) -> None:
        """The sensor's data waiting, as the planner's network says: the bytes of its next read."""
        with self._lock:
            self._data_bytes[sensor.id] = float(sensor.data_bytes)

    def snapshot(self) -> dict:
        """The sortie count and whether the vehicle is on the dock (landed, or waiting for the
        turnaround before its next sortie); the autopilot keeps the rest, and flies on while its
        proxy is down."""
        with self._lock:
            return {"sortie": self.sortie, "landed": self._landed, "turnaround": self._next is not None}

    def reattach(self, snapshot: dict | None, route: FlightRoute | None, started: bool,
                 read: Sequence[int], now: float) -> bool:
        """Re-attach to the vehicle, which flew on while its proxy was down (so: False). The sensors
        the proxy reported read stay collected, whatever the vehicle is found to have done
        meanwhile; the route is loaded again (adopted as it is when the vehicle flies it, see
        :meth:`_attach`) and, when it had started, the vehicle started. A vehicle that had landed
        stays on the dock with its route (nothing uploaded, not started again); one that waited
        for its turnaround waits again (from the start: a swap seen before is not known)."""
        saved = snapshot or {}
        with self._lock:
            self.sortie = int(saved.get("sortie", 0))
        if route is None:
            return False
        with self._lock:
            self._collected = list(dict.fromkeys([*self._collected, *read]))
            if saved.get("landed"):
                self._plan, self._started = build_mission(route, self.autopilot), started
                self._flying = self._landed = True
                return False
        if saved.get("turnaround"):
            self._await_turnaround(route)
        self.load_route(route, now)
        if started:
            self.start(now)
        return False

    @property
    def link_ok(self) -> bool:
        """Always: a link lost to the vehicle is a LOST status, which the proxy publishes."""
        return True

    def step(self, now: float) -> VehicleStatus:
        """The status from the latest telemetry (non-blocking)."""
        link = self.link
        tel = link.telemetry() if link is not None else None
        with self._lock:
            plan, next_route, sortie = self._plan, self._next, self.sortie
            if tel is not None:
                self._clock.observe(tel.boot_s, now)
            state, detail = self._state(tel)
            if tel is not None and plan is not None and self._flying and not self._switching:
                self._update_done(tel, plan)
            missed = dict(self._missed)
            if state in (VehicleState.LANDED, VehicleState.FAILED, VehicleState.LOST):
                # LOST's detail counts the seconds: the reason must not change at every step
                reason = (f"link lost: no HEARTBEAT for over {self.heartbeat_timeout_s:g} s"
                          if state == VehicleState.LOST else detail if state == VehicleState.FAILED else "landed")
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
            if state in (VehicleState.EN_ROUTE, VehicleState.COLLECTING) and tel.battery_time_s is not None:
                self.battery.add(tel.battery_time_s, pct)  # cruise and hover only (see .battery)
            if plan is not None or next_route is not None:
                r = next_route or plan.route
                if tel.position_valid:
                    e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, r.dock_lat, r.dock_lon, 0.0)
                    x, y = r.dock_x + float(e), r.dock_y + float(n)
                else:
                    x, y, lat, lon = r.dock_x, r.dock_y, r.dock_lat, r.dock_lon
                if self._flying and plan is not None:
                    wp = plan.waypoint_index(max(tel.mission_current, self._progress))
                    if state == VehicleState.EN_ROUTE and wp >= 0:
                        w = r.waypoints[wp]
                        if math.hypot(w.x - x, w.y - y) <= AT_WAYPOINT_M and not w.pass_through:
                            state = VehicleState.COLLECTING
        return VehicleStatus(self.uav_id, state, x, y, z, lat, lon, self.battery.seconds_left(pct), pct,
                             wp, collected, missed, detail,
                             plan_id=next_route.plan_id if next_route is not None  # the one it flies next
                             else plan.route.plan_id if plan is not None else None, sortie=sortie)  # the mission on board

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
        if self._lost:
            return VehicleState.LOST, self._lost
        if tel is None or tel.heartbeat_time is None:
            return VehicleState.IDLE, "waiting for the vehicle's HEARTBEAT"
        age = time.monotonic() - tel.heartbeat_time
        if self._landed or self._next is not None:
            return self._on_dock(tel, age)
        if age > self.heartbeat_timeout_s:
            return VehicleState.LOST, f"link lost: no HEARTBEAT for {age:.1f} s"
        if tel.armed:
            self._flying = self._flying or (self._started and self._plan is not None)
        elif self._flying:
            self._landed = True
        if self._landed:
            return VehicleState.LANDED, ""
        if not self._flying or self._plan is None:
            waiting = self._started and not tel.ready_to_arm
            return VehicleState.IDLE, (f"waiting for pre-arm checks ({tel.status_text})" if waiting else "")
        if self._returning:
            return VehicleState.RETURNING, ""
        if not self._switching:
            self._progress = max(self._progress, tel.mission_current)
        seq = self._progress
        if seq <= self._plan.takeoff_seq:
            return VehicleState.TAKING_OFF, ""
        if self._plan.waypoint_index(seq) >= 0:
            return VehicleState.EN_ROUTE, ""
        return VehicleState.RETURNING, ""

    def _on_dock(self, tel, age: float) -> tuple[VehicleState, str]:
        """The state after landing: LANDED, IDLE once given the next sortie; note the vehicle
        going away and coming back (a swap)."""
        if age > self.heartbeat_timeout_s:
            self._away = True
        elif self._away:  # back: its streams asked for again, its boot time tells a swap from a dropout
            self._away, self._reacquire = False, True
            self._jobs.put((self._reacquire_job, None))
        if tel.boot_s is not None:
            if self._boot_s is not None and tel.boot_s < self._boot_s:
                self._came_back, self._fence_on = "it booted again", not self.fence  # perhaps another autopilot
            self._boot_s = tel.boot_s
        state = VehicleState.LANDED if self._landed else VehicleState.IDLE
        if self._away:
            return state, f"turnaround: no HEARTBEAT for {age:.0f} s (a battery swap?)"
        ready = self._turnaround_ready(tel)
        if self._landed:
            return state, f"turnaround: ready ({ready})" if ready else f"turnaround: {self._not_ready(tel)}"
        if self._next is not None:
            return state, f"turnaround: {self._not_ready(tel)}" if not ready else \
                f"turnaround over ({ready}), " + ("uploading" if tel.ready_to_arm else "waiting to be able to arm")
        return state, ""

    def _turnaround_ready(self, tel) -> str:
        """Why the vehicle is ready for its next sortie ("" while it is not)."""
        if self._confirmed:
            return "the operator confirmed the swap"
        if self._came_back:
            return f"swapped: {self._came_back}"
        if tel.battery_pct is not None and tel.battery_pct >= self.turnaround_battery_pct:
            return f"battery {tel.battery_pct:.0f} %"
        return ""

    def _not_ready(self, tel) -> str:
        pct = "unknown" if tel.battery_pct is None else f"{tel.battery_pct:.0f} %"
        if self._turnaround_ready(tel):
            why = "no valid position" if not tel.position_valid else f"pre-arm checks ({tel.status_text})"
            return f"{self._turnaround_ready(tel)}, but it cannot arm: {why}"
        return f"battery {pct} below {self.turnaround_battery_pct:g} %, no new boot (a swap) seen and none confirmed"

    def _update_done(self, tel, plan: MissionPlan) -> None:
        """Waypoints completed: MISSION_ITEM_REACHED, or MISSION_CURRENT already past them; their
        sensors read at the vehicle's time then (see the module docstring)."""
        reached: dict[int, float | None] = {}
        for seq, vehicle_s in tel.reached[self._reached_offset:]:
            reached.setdefault(seq, vehicle_s)
        for i, seq in enumerate(plan.waypoint_seqs):
            if i not in self._done and (seq in reached or self._progress > seq):
                self._done.add(i)
                end_s = reached.get(seq) or tel.mission_current_s or tel.boot_s
                for sid in plan.route.waypoints[i].sensor_ids:
                    if sid in self._collected or sid in self._missed:
                        continue
                    if self._stalled:
                        self._missed[sid] = STALL_REASON
                    else:
                        self._collected.append(sid)
                        self._note_read(sid, end_s, plan.items[seq].param1)

    def _note_read(self, sensor_id: int, end_s: float | None, hold_s: float) -> None:
        """Sensor ``sensor_id`` read in the hover of ``hold_s`` vehicle seconds ending at vehicle time ``end_s``."""
        end = self._clock.to_node(end_s) if end_s is not None else None
        if end is None:
            return  # no vehicle time seen: the proxy times it
        self.reads = {**self.reads, (self.sortie, sensor_id): Read(end, hold_s * self._clock.rate,
                                                                    self._data_bytes.get(sensor_id))}

    def _pending_sensors(self) -> list[int]:
        if self._next is not None:
            return [sid for w in self._next.waypoints for sid in w.sensor_ids]
        if self._plan is None:
            return []
        return [sid for i, w in enumerate(self._plan.route.waypoints) if i not in self._done
                for sid in w.sensor_ids if sid not in self._collected]

    # -- worker ---------------------------------------------------------------------------------
    def _work(self) -> None:
        try:
            self._connect()
        except TimeoutError as exc:
            with self._lock:
                self._lost = str(exc)
            return
        except Exception as exc:  # noqa: BLE001 - any connection problem is reported, not raised
            self._fail(f"connect {self.connection}: {exc}")
            return
        while not self._stop.is_set():
            fn, arg = self._jobs.get()
            if fn is None or self._stop.is_set():
                return
            while not self._stop.is_set():
                try:
                    fn(arg)
                    if self._failed:
                        return
                    break
                except (CommandError, MissionUploadError, MissionDownloadError, ParamError, TimeoutError) as exc:
                    if self._link_down():  # LOST meanwhile: run the job again once the vehicle is back
                        self._wait_link()
                        continue
                    self._fail(str(exc))
                    return
                except Exception as exc:  # noqa: BLE001 - the worker reports, never dies silently
                    self._fail(f"{type(exc).__name__}: {exc}")
                    return

    def _link_down(self) -> bool:
        age = self.link.heartbeat_age() if self.link is not None else None
        return age is None or age > self.heartbeat_timeout_s or not self.link.connected

    def _wait_link(self) -> None:
        """Until HEARTBEATs come again; then ask for the streams anew (a vehicle that rebooted
        forgot them) and forget its health until it reports again."""
        while self._link_down() and not self._stop.wait(0.1):
            pass
        if not self._stop.is_set():
            self.link.forget_health()
            self.link.request_streams(self.stream_rates, **self._cmd_kw)

    def _turnaround(self, deadline: float) -> None:
        """Until the vehicle is ready for its next sortie (see the module docstring); not ready
        by ``deadline`` -> FAILED."""
        while True:
            self._reacquire_job(None)
            tel = self.link.telemetry()
            with self._lock:
                ready = self._turnaround_ready(tel) and not self._away and tel.ready_to_arm
                why = self._not_ready(tel) if not self._away else "no HEARTBEAT (a battery swap not finished?)"
            if ready:
                break
            if time.monotonic() > deadline or self._stop.is_set():
                self._fail(f"not ready after turnaround: {why} (waited {self.turnaround_timeout_s:g} s)")
                return
            self._stop.wait(0.05)
        with self._lock:
            self._came_back, self._confirmed = "", False

    def _reacquire_job(self, _arg) -> None:
        """A vehicle back on the dock after a silence may have rebooted and forgotten its streams:
        ask again (a refusal retried at the next call) and forget its health until it reports again."""
        with self._lock:
            reacquire, self._reacquire = self._reacquire, False
        if not reacquire:
            return
        self.link.forget_health()
        try:
            self.link.request_streams(self.stream_rates, **self._cmd_kw)
        except CommandError:
            with self._lock:
                self._reacquire = True

    def _fail(self, detail: str) -> None:
        with self._lock:
            self._failed = detail

    def _connect(self) -> None:
        deadline = time.monotonic() + self.connect_timeout_s
        while self.link is None:
            try:
                self.link = MavLink(self.connection, self.target_system, self.target_component, signing_key=self._key)
            except OSError as exc:
                if time.monotonic() > deadline or self._stop.is_set():
                    raise TimeoutError(f"no vehicle at {self.connection} in {self.connect_timeout_s:g} s: {exc}")
                time.sleep(1.0)
        if not self.link.wait_heartbeat(max(0.0, deadline - time.monotonic())):
            raise TimeoutError(f"no HEARTBEAT from system {self.target_system} on {self.connection} "
                               f"in {self.connect_timeout_s:g} s")
        self.link.request_streams(self.stream_rates, **self._cmd_kw)

    def _verified_upload(self, plan: MissionPlan) -> None:
        """Upload ``plan``, read it back and compare; raise MissionUploadError on a difference."""
        upload_mission(self.link, plan.items, **self._mission_kw)
        diffs = mission_differences(plan, download_mission(self.link, **self._mission_kw))
        if diffs:
            raise MissionUploadError(None, "the vehicle's mission differs from the plan: " + "; ".join(diffs[:3]))

    def _put_fence(self) -> None:
        """Give the vehicle the airspace as its fence (uploaded unless it already has it, read
        back and compared), then have ArduCopter enforce it (:func:`~..mavlink.fence.fence_params`)."""
        kw = {"mission_type": mav.MAV_MISSION_TYPE_FENCE, **self._mission_kw}
        if fence_differences(self.fence, download_mission(self.link, **kw)):
            upload_mission(self.link, self.fence, **kw)
            diffs = fence_differences(self.fence, download_mission(self.link, **kw))
            if diffs:
                raise MissionUploadError(None, "the vehicle's fence differs from the airspace: " + "; ".join(diffs[:3]))
        if self.autopilot == "ardupilot":
            have = {name: get_param(self.link, name, **self._cmd_kw) for name in ("FENCE_ENABLE", "FENCE_TYPE")}
            for name, value in fence_params(have["FENCE_ENABLE"], have["FENCE_TYPE"]).items():
                set_param(self.link, name, value, **self._cmd_kw)
        self._fence_on = True

    def _upload(self, plan: MissionPlan) -> None:
        if not self._fence_on:  # the fence before the first mission
            self._put_fence()
        link = self.link
        tel = link.telemetry
        with self._lock:
            in_flight = self._flying and not self._landed
            fresh = self._plan is None  # nothing of ours on the vehicle yet
        if fresh and tel().armed:  # the proxy restarted while the vehicle flies
            if self._attach(plan):
                return
            with self._lock:
                self._started = self._flying = in_flight = True
        with self._lock:
            self._switching = True  # MISSION_CURRENT may number items of either plan meanwhile
        first = plan.waypoint_seqs[0] if plan.waypoint_seqs else plan.land_seq
        if in_flight:
            self._set_mode(self._hold_mode(), time.monotonic() + self.arm_timeout_s)
        reached_before = len(tel().reached)  # once held: what arrives before the HEARTBEAT showing it is older
        self._verified_upload(plan)
        if in_flight:
            set_current_item(link, first, **self._cmd_kw)
            deadline = time.monotonic() + 3.0
            while tel().mission_current != first and time.monotonic() < deadline:
                time.sleep(0.02)
        with self._lock:  # the new plan is the vehicle's from here on
            self._plan, self._reached_offset, self._done, self._next = plan, reached_before, set(), None
            self._progress = first if in_flight else -1
            self._switching = self._stalled = False
        if in_flight:
            self._set_mode(self._mission_mode(), time.monotonic() + self.arm_timeout_s)

    def _attach(self, plan: MissionPlan) -> bool:
        """Re-attach to a vehicle already flying ``plan`` (proxy restarted): True when its mission
        equals the plan, which is then adopted as it is, progress from MISSION_CURRENT."""
        if mission_differences(plan, download_mission(self.link, **self._mission_kw)):
            return False
        with self._lock:
            self._plan, self._reached_offset, self._done = plan, len(self.link.telemetry().reached), set()
            self._started = self._flying = True
            self._progress = self.link.telemetry().mission_current
        return True

    def _hold_mode(self) -> tuple[tuple, int]:
        if self.autopilot == "ardupilot":
            return (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, COPTER_GUIDED), COPTER_GUIDED
        return (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_AUTO, PX4_LOITER), (PX4_LOITER << 24) | (PX4_AUTO << 16)

    def _mission_mode(self) -> tuple[tuple, int]:
        if self.autopilot == "ardupilot":
            return (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, COPTER_AUTO), COPTER_AUTO
        return (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_AUTO, PX4_MISSION), (PX4_MISSION << 24) | (PX4_AUTO << 16)

    def _set_mode(self, mode: tuple[tuple, int], deadline: float) -> None:
        params, custom = mode
        tel = self.link.telemetry
        self._command_until(mav.MAV_CMD_DO_SET_MODE, params, lambda: tel().custom_mode == custom, deadline)

    def _command_until(self, command: int, params: tuple, done: Callable[[], bool], deadline: float) -> None:
        """Send ``command`` until ``done()`` holds (seen in a HEARTBEAT); retry :data:`RETRYABLE`
        every ``retry_period_s`` until ``deadline``."""
        while True:
            if done():
                return
            try:
                send_command(self.link, command, params, **self._cmd_kw)
            except CommandError as exc:
                if exc.result not in RETRYABLE or time.monotonic() > deadline:
                    raise
                self._stop.wait(self.retry_period_s)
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

    def _wait_ready(self) -> None:
        """Until the vehicle reports it can arm (see the module docstring); streams re-requested
        every 3 s without position, as a rebooted vehicle has forgotten them."""
        deadline = time.monotonic() + self.position_timeout_s
        next_request = time.monotonic() + 3.0
        while not (tel := self.link.telemetry()).ready_to_arm:
            if self._link_down():
                self._wait_link()
                continue
            if time.monotonic() > deadline or self._stop.is_set():
                why = "no valid position" if not tel.position_valid else f"pre-arm checks ({tel.status_text})"
                raise TimeoutError(f"not ready to arm in {self.position_timeout_s:g} s: {why}")
            if not tel.position_valid and time.monotonic() > next_request:
                self.link.request_streams(self.stream_rates, **self._cmd_kw)
                next_request = time.monotonic() + 3.0
            time.sleep(0.05)

    def _start_sequence(self, _arg) -> None:
        if self._plan is None:
            raise RuntimeError("start before a route was loaded")
        tel = self.link.telemetry
        with self._lock:
            attached = self._flying
        if attached:  # re-attached to a vehicle in flight
            return
        self._wait_ready()
        deadline = time.monotonic() + self.arm_timeout_s
        armed = (mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), lambda: tel().armed)
        if self.autopilot == "ardupilot":
            while not tel().armed:
                self._set_mode(self._hold_mode(), deadline)
                try:
                    self._command_until(*armed, deadline)
                except (CommandError, TimeoutError):
                    if tel().custom_mode == COPTER_GUIDED or time.monotonic() > deadline:
                        raise  # refused for another reason than GUIDED falling back
            self._command_until(mav.MAV_CMD_MISSION_START, (0, 0), lambda: tel().custom_mode == COPTER_AUTO, deadline)
        else:
            self._command_until(*armed, deadline)
            self._set_mode(self._mission_mode(), deadline)
        with self._lock:
            self._flying = True

    def _airborne(self) -> bool:
        with self._lock:
            return self._flying and not self._landed and not self._returning

    def _stall_hold(self, _arg) -> None:
        if not self._airborne():
            return
        mode = ((mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, COPTER_BRAKE), COPTER_BRAKE) \
            if self.autopilot == "ardupilot" else self._hold_mode()
        try:
            self._set_mode(mode, time.monotonic() + self.arm_timeout_s)
        except CommandError as exc:
            raise CommandError(exc.command, exc.result, "hold after a stall: " + ("BRAKE" if self.autopilot ==
                                                                                  "ardupilot" else "AUTO.LOITER"))
        except TimeoutError as exc:
            raise TimeoutError(f"hold after a stall: {exc}") from None

    def _stall_resume(self, _arg) -> None:
        """Waypoints passed up to now were passed in the stall (the hold is in effect: the mode
        change's HEARTBEAT came after them); then AUTO again."""
        tel = self.link.telemetry()
        with self._lock:
            if not self._stalled:  # a new plan went up meanwhile and resumed
                return
            if self._plan is not None and self._flying and not self._switching:
                self._state(tel)
                self._update_done(tel, self._plan)
            self._stalled = False
        if self._airborne():
            self._set_mode(self._mission_mode(), time.monotonic() + self.arm_timeout_s)

    def _rtl(self, _arg) -> None:
        with self._lock:
            airborne = self._flying and not self._landed
        if airborne:
            send_command(self.link, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, (), **self._cmd_kw)
