"""One UAV flown through its proxy, on any backend: routes, stalls, holds, restarts, uploads.

:class:`VehicleSession` is what a proxy does between its messages and a
:class:`~.base.VehicleBackend`, without ROS: the node hands it the routes it read (as
:class:`FlightRoute`), its timer ticks and its mission store, and publishes what it returns.
Times: ``now`` is the node clock (s, simulated with ``use_sim_time``), ``wall`` a monotonic
wall clock (s).

- Routes: one is taken only when its plan id is newer than the current (or waiting) one, and
  waits while the clock has not started, so that fault times count from a real take-off. The
  first route with waypoints starts the vehicle (an empty one keeps it on the ground); later
  ones are re-plans, or a campaign's next sortie when the vehicle landed and stands IDLE again;
  an empty re-plan for a vehicle in a terminal state is not sent to it.
- Stalls: more than ``stall_s`` between ticks (the process was stopped or overloaded) puts the
  vehicle on hold (:meth:`~.base.VehicleBackend.hold`) until a route message has been read since
  the stall began and the clock runs, at most ``stall_hold_s`` (a stall too short to be
  re-planned costs that much), so that a re-plan made meanwhile takes effect before the vehicle
  reads a sensor given to another.
- Restarts: the session's state is committed with the backend's snapshot before each status is
  published. Restarted, the vehicle carries on (:meth:`~.base.VehicleBackend.reattach`) and holds
  as after a stall when it stood still meanwhile, or when it flew on and the proxy was down for
  longer than a stall.
- Uploads: each hello/upload outcome is handed over once, with the collection point of the
  latest route that visits its sensor.
- The plan a status names (:attr:`Tick.plan_id`) is the vehicle's: a route is the vehicle's once
  its backend reports flying it (an autopilot: once its upload is verified, or the vehicle found
  flying it after a restart), not when the session loads it; until then the status names the plan
  the vehicle last had (0: none). That plan survives a restart of the proxy.
- Health: each tick words the node's and the vehicle link's diagnostics (:class:`Health`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Protocol

from ..core.vehicle import TERMINAL_STATES, FlightRoute, VehicleState, VehicleStatus, route_from_data, route_to_data
from .base import VehicleBackend
from .outcomes import Upload, UploadOutcomes

if TYPE_CHECKING:
    from ..mission_store import MissionStore


class Log(Protocol):
    """Where the session says what it does (a ROS node's logger, or :mod:`logging`'s)."""

    def debug(self, msg: str) -> None: ...

    def info(self, msg: str) -> None: ...

    def warning(self, msg: str) -> None: ...

    def error(self, msg: str) -> None: ...


@dataclass(frozen=True)
class Health:
    """The proxy's diagnostics: its own and the vehicle link's, each a level (``ok``, ``warn`` or
    ``error``, as :class:`..core.mission.monitor.Health`) and a one-line message."""

    level: str
    message: str
    link_level: str
    link_message: str


@dataclass(frozen=True)
class Tick:
    """What one timer tick gives the node to publish."""

    status: VehicleStatus
    plan_id: int  # the plan the status names: the vehicle's (see VehicleSession.vehicle_plan_id)
    holding: bool  # the vehicle holds after a stall or restart
    publish: bool  # False once the backend's link is lost: the node publishes nothing more
    health: Health


class VehicleSession:
    """Drives ``backend``, the vehicle of ``uav_id``; ``sizes`` (sensor id -> bytes) gives the
    bytes of a read known only from a status."""

    def __init__(self, uav_id: str, backend: VehicleBackend, sizes: Mapping[int, float], stall_s: float,
                 stall_hold_s: float, log: Log) -> None:
        if stall_s <= 0 or stall_hold_s < 0:
            raise ValueError(f"need stall_s > 0 and stall_hold_s >= 0, not {stall_s} and {stall_hold_s}")
        self.uav_id, self.backend, self.log = uav_id, backend, log
        self.stall_s, self.stall_hold_s = stall_s, stall_hold_s
        self.route: FlightRoute | None = None  # the route loaded on the backend
        self.pending: FlightRoute | None = None  # accepted, waiting for the clock to start
        self.started = False
        self.cp_of: dict[int, int] = {}  # sensor id -> cp id of the latest route visiting it
        self.outcomes = UploadOutcomes(sizes)
        self._silent = self._failed = False
        self._hold_since: float | None = None  # wall time a hold after a stall began
        self._route_heard: float | None = None  # wall time of the latest route message for this UAV
        self._stall_began = 0.0  # wall time of the last tick before the stall being held out
        self._last_tick: float | None = None
        #: the plan of the route the vehicle has, as its backend last reported (0: none yet)
        self.vehicle_plan_id = 0

    # -- routes ------------------------------------------------------------------------------
    def offer(self, route: FlightRoute, now: float, wall: float, clock_started: bool) -> bool:
        """Take ``route``, read in a message for this UAV (see :meth:`heard_route`), when its plan
        is newer (loaded at once when the clock runs); returns whether it was taken."""
        newest = self.pending or self.route
        if newest is not None and route.plan_id <= newest.plan_id:
            self.log.warning(f"ignored route of plan {route.plan_id}: plan {newest.plan_id} is current")
            return False
        self.pending = route
        if clock_started:
            self._apply_pending(now, wall)
        else:
            self.log.info(f"route of plan {route.plan_id} held until the clock starts")
        return True

    def heard_route(self, wall: float) -> None:
        """A route message for this UAV was read (even a stale or malformed one ends a hold: it
        proves that nothing newer is out)."""
        self._route_heard = wall

    def _apply_pending(self, now: float, wall: float) -> None:
        self._note_stall(now, wall)  # a route read first after a stall: the time stood still
        route, self.pending = self.pending, None
        if self._hold_since is not None:
            self.backend.hold(now)  # the time since the stall or restart was spent holding, not flying
        if self.started and not route.waypoints:
            state = self.backend.step(now).state
            if state in TERMINAL_STATES:  # e.g. an empty re-plan for a LOST vehicle: nothing to send
                self.route = route
                self.log.info(f"plan {route.plan_id} has nothing for {self.uav_id}, which is "
                              f"{state.name}: not sent to the vehicle")
                return
        try:
            self.backend.load_route(route, now)
        except ValueError as exc:  # e.g. a route the autopilot's mission format cannot hold
            self.log.error(f"backend rejected route of plan {route.plan_id}: {exc}")
            return
        for wp in route.waypoints:
            for sid in wp.sensor_ids:
                self.cp_of[sid] = wp.cp_id
        self.route = route
        self._hold_since = None  # the newest route is in: no need to hold any longer
        sensors = sum(len(w.sensor_ids) for w in route.waypoints)
        if self.started and route.waypoints and self.backend.step(now).state is VehicleState.IDLE:
            self.backend.start(now)  # landed, recharged and given the next sortie of a campaign
            self.log.info(f"next sortie: plan {route.plan_id}, {len(route.waypoints)} waypoints, {sensors} sensors")
        elif self.started:
            self.log.info(f"re-planned: plan {route.plan_id}, {len(route.waypoints)} waypoints")
        elif route.waypoints:
            self.backend.start(now)
            self.started = True
            self.log.info(f"taking off: plan {route.plan_id}, {len(route.waypoints)} waypoints, {sensors} sensors")
        else:
            self.log.info(f"plan {route.plan_id} has nothing for {self.uav_id}: staying on the ground")

    def confirm_swap(self) -> tuple[bool, str]:
        """The operator confirms the vehicle's battery swap (see
        :meth:`~.base.VehicleBackend.confirm_swap`): whether it was taken, and what was done."""
        try:
            done = self.backend.confirm_swap()
        except ValueError as exc:
            self.log.warning(f"swap confirmation refused: {exc}")
            return False, str(exc)
        self.log.info(done)
        return True, done

    # -- ticks -------------------------------------------------------------------------------
    def tick(self, now: float, wall: float, clock_started: bool) -> Tick:
        """Load a route waiting for the clock, end or go on with a hold, and step the backend."""
        self._note_stall(now, wall)
        if self.pending is not None and clock_started:
            self._apply_pending(now, wall)
        holding = self._holding(now, wall, clock_started)
        status = self.backend.hold(now) if holding else self.backend.step(now)
        if status.state is VehicleState.FAILED and not self._failed:
            self._failed = True
            self.log.error(f"{self.uav_id}: vehicle FAILED: {status.detail}")
        publish = self.backend.link_ok
        if not publish and not self._silent:
            self.log.warning(f"{self.uav_id}: link lost at t={now:.1f} s, publishing stopped")
        self._silent = not publish
        if status.plan_id is not None:  # None: no route of ours on the vehicle as far as its backend knows
            self.vehicle_plan_id = status.plan_id
        return Tick(status, self.vehicle_plan_id, holding, publish, self._health(status, holding, publish))

    def _health(self, status: VehicleStatus, holding: bool, link_ok: bool) -> Health:
        """FAILED or LOST is an error, a hold a warning; the link is lost when the backend's is, or
        when the vehicle is LOST (its MAVLink link, the node still up)."""
        state = status.state.name + (f" ({status.detail})" if status.detail else "")
        plan = self.route.plan_id if self.route is not None else "-"
        level = "error" if status.state in (VehicleState.FAILED, VehicleState.LOST) else "warn" if holding else "ok"
        lost = ("link lost" if not link_ok else f"link lost ({status.detail})"
                if status.state == VehicleState.LOST else "")
        return Health(level, f"{state}, plan {plan}, battery {status.battery_s:.0f} s"
                      + (", holding after a stall" if holding else ""), "error" if lost else "ok", lost or "link up")

    def _note_stall(self, now: float, wall: float) -> None:
        """Start a hold when the node has not run for ``stall_s`` (a tick or a route loaded)."""
        if self._last_tick is not None and wall - self._last_tick > self.stall_s and self.started:
            self.log.warning(f"{self.uav_id}: stalled for {wall - self._last_tick:.1f} s wall; "
                             "holding until a route message is read")
            self._hold_since, self._stall_began = wall, self._last_tick  # a route read since the stall began counts
            self.backend.hold(now)  # before any step: what a MAVLink vehicle did meanwhile is no read
        self._last_tick = wall

    def _holding(self, now: float, wall: float, clock_started: bool) -> bool:
        """Whether the vehicle still holds after a stall: until a route message has been read
        since the stall began (a restarted node's subscription gets the latched one; a stopped
        one, the re-plan made meanwhile; a stale one proves nothing newer is out) and the clock
        runs, at most ``stall_hold_s``."""
        if self._hold_since is None:
            return False
        heard = self._route_heard is not None and self._route_heard >= self._stall_began and self.pending is None
        if clock_started and (heard or wall - self._hold_since >= self.stall_hold_s):
            self.log.info(f"{self.uav_id}: hold after stall ended after {wall - self._hold_since:.1f} s"
                          + ("" if heard else " without a route message"))
            self._hold_since = None
            self.backend.resume(now)  # on the route it has
        return self._hold_since is not None

    # -- uploads -----------------------------------------------------------------------------
    def uploads(self, status: VehicleStatus, now: float) -> list[tuple[Upload, int]]:
        """The hello/upload outcomes not handed over yet, each with its collection point (0: none)."""
        new = [(up, self.cp_of.get(up.sensor_id, 0)) for up in self.outcomes.new(self.backend, status, now)]
        for up, cp_id in new:
            if up.ok:  # one call site per severity: rclpy forbids changing it between calls
                self.log.debug(f"sensor {up.sensor_id} at cp {cp_id}: {int(up.data_bytes)} bytes in {up.upload_s:.1f} s")
            else:
                self.log.warning(f"sensor {up.sensor_id} at cp {cp_id}: not read ({up.reason})")
        return new

    # -- state on disk -----------------------------------------------------------------------
    def save(self, store: MissionStore, saved_at: float) -> None:
        """Commit what a restarted proxy needs to carry on; ``saved_at``: epoch wall time (s)."""
        with store.transaction():
            store.put("proxy", {
                "route": None if self.route is None else route_to_data(self.route), "started": self.started,
                "cp_of": {str(k): v for k, v in self.cp_of.items()}, "saved_at": saved_at,
                "vehicle_plan_id": self.vehicle_plan_id,
                **self.outcomes.to_data()})
            snapshot = self.backend.snapshot()
            if snapshot is not None:
                store.put("vehicle", snapshot)

    def restore(self, store: MissionStore, now: float, wall: float, epoch: float) -> None:
        """Carry on from what an earlier run left in ``store`` (nothing: a fresh start);
        ``epoch``: the epoch wall time (s), which tells how long the proxy was down."""
        saved = store.get("proxy")
        if saved is None:
            return
        self.route = None if saved["route"] is None else route_from_data(saved["route"])
        self.started = saved["started"]
        self.cp_of = {int(k): v for k, v in saved["cp_of"].items()}
        self.vehicle_plan_id = int(saved.get("vehicle_plan_id", 0))
        self.outcomes.restore(saved)
        if self.backend.reattach(store.get("vehicle"), self.route, self.started, self.outcomes.read(), now):
            self._hold_since = self._stall_began = wall  # it stood still while the proxy was down
        elif self.started and self.route is not None:
            down = epoch - saved.get("saved_at", -math.inf)
            if down > self.stall_s:  # a stall: held, and what it passed meanwhile is no read
                self.log.warning(f"{self.uav_id}: down for {down:.1f} s wall; holding until a route message is read")
                self._hold_since = self._stall_began = wall
                self.backend.hold(now)
        self.log.info(f"{self.uav_id}: resumed plan {self.route.plan_id if self.route else '-'}")
