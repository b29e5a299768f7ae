"""Kinematic simulator backend: one UAV flying its route event by event.

The vehicle climbs for ``takeoff_landing_s / 2`` (half the paper's t0), flies straight
lines at ``speed_mps``, hovers at each waypoint while its sensors are read one by one
(a hello, then the upload; a sensor that does not answer costs only the hello time),
flies to the dock and descends for the other half of t0. Flight and hover drain one second
of endurance per second. When the battery left reaches what the flight to the dock, the
landing and the reserve need, the vehicle gives up the rest of its route and returns.
The planner's ``FlightWaypoint.hover_s`` is an estimate and is not used here: the hover
lasts as long as the uploads actually take.

Each hello/upload that ends (read, refused, or cut short by a return, a failure or a new
route) is appended to :attr:`SimBackend.uploads` for the node to publish as ``SensorData``.

:meth:`SimBackend.step` integrates exactly between events (arrivals, upload ends, the
reserve crossing, an empty battery, injected faults), so one large step equals many small.

:meth:`SimBackend.snapshot` gives the vehicle's whole state as JSON-ready data and
:meth:`SimBackend.restore` puts it back (the proxy keeps it in its mission store and, restarted,
hands it to :meth:`SimBackend.reattach`), and
:meth:`SimBackend.hold` lets time pass with the vehicle standing still (a stalled or
restarted proxy: the simulated vehicle lives in its process, and stops with it).

When the injected link loss has happened, :attr:`SimBackend.link_ok` is False, every status
carries ``detail="link lost"`` and the node must stop publishing it; the vehicle keeps
flying its last route and ignores new routes and return orders (it cannot hear them).
"""

from __future__ import annotations

import enum
import math
from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import pymap3d

from .outcomes import Upload
from .sensor_field import SensorField, SimulatedSensor
from ..core.scenario import Scenario, Uav
from ..core.vehicle import FlightRoute, VehicleState, VehicleStatus, route_from_data, route_to_data

#: Battery margin (s) within which the reserve counts as reached, absorbing rounding.
RESERVE_TOLERANCE_S = 1e-9

RESERVE_REACHED = "battery reserve reached"
LINK_LOST = "link lost"


#: Battery (s) a vehicle may overdraw by rounding before it counts as depleted.
DEPLETION_SLACK_S = 1e-6


@dataclass(frozen=True)
class Faults:
    """Faults to inject, each at a time in seconds after :meth:`SimBackend.start` (None: never)."""

    fail_at_s: float | None = None  # the vehicle fails and stops where it is
    battery_fault_at_s: float | None = None  # the battery suddenly loses ...
    battery_fault_drop_pct: float = 50.0  # ... this many percentage points of endurance
    link_lost_at_s: float | None = None  # the vehicle stops hearing and being heard


@dataclass
class _Reading:
    """The hello/upload in progress: ``refusal`` set when the sensor did not answer."""

    sensor_id: int
    duration_s: float
    left_s: float
    refusal: str | None


class _Phase(enum.Enum):
    IDLE = enum.auto()
    CLIMB = enum.auto()
    TRANSIT = enum.auto()
    HOVER = enum.auto()
    HOME = enum.auto()  # flying to the dock
    DESCEND = enum.auto()  # landing at the dock
    LANDED = enum.auto()
    FAILED = enum.auto()


_STATE = {
    _Phase.IDLE: VehicleState.IDLE,
    _Phase.CLIMB: VehicleState.TAKING_OFF,
    _Phase.TRANSIT: VehicleState.EN_ROUTE,
    _Phase.HOVER: VehicleState.COLLECTING,
    _Phase.HOME: VehicleState.RETURNING,
    _Phase.DESCEND: VehicleState.RETURNING,
    _Phase.LANDED: VehicleState.LANDED,
    _Phase.FAILED: VehicleState.FAILED,
}

_AIRBORNE = frozenset({_Phase.CLIMB, _Phase.TRANSIT, _Phase.HOVER, _Phase.HOME, _Phase.DESCEND})


def sim_vehicle(scenario: Scenario, uav: Uav, faults: Faults) -> SimBackend:
    """The simulated vehicle of ``uav`` over the scenario's sensor field."""
    field = SensorField(
        [SimulatedSensor(s.id, s.x, s.y, s.data_bytes, s.alive) for s in scenario.sensors],
        link_range_m=scenario.link_range_m, link_rate_Bps=scenario.hover.link_rate_Bps,
        hello_s=scenario.hover.hello_s,
    )
    return SimBackend(
        uav.id, uav.start_x, uav.start_y, speed_mps=uav.speed_mps, endurance_s=uav.endurance_s,
        reserve_s=uav.reserve_s, takeoff_landing_s=uav.t0_s, sensor_field=field, faults=faults,
        origin=(scenario.origin_lat, scenario.origin_lon, scenario.origin_alt),
    )


class SimBackend:
    """A simulated UAV implementing :class:`~.base.VehicleBackend`.

    ``origin`` is the geodetic (lat, lon, alt) of the local ENU frame; without it, lat/lon
    are placed around the route's dock (exact when the dock is the ENU origin; NaN before
    any route is loaded).
    """

    def __init__(
        self,
        uav_id: str,
        start_x: float,
        start_y: float,
        speed_mps: float,
        endurance_s: float,
        reserve_s: float,
        takeoff_landing_s: float,
        sensor_field: SensorField,
        faults: Faults | None = None,
        origin: tuple[float, float, float] | None = None,
    ) -> None:
        if speed_mps <= 0 or endurance_s <= 0 or reserve_s < 0 or takeoff_landing_s < 0:
            raise ValueError("need speed_mps > 0, endurance_s > 0, reserve_s >= 0, takeoff_landing_s >= 0")
        self.uav_id = uav_id
        self.speed = speed_mps
        self.endurance_s = endurance_s
        self.reserve_s = reserve_s
        self.half_t0 = takeoff_landing_s / 2
        self.field = sensor_field
        self.faults = faults or Faults()
        self.origin = origin
        self.transitions: list[tuple[float, VehicleState]] = []  # (time, state entered)
        self.uploads: list[Upload] = []  # every hello/upload that ended, in order
        self.reads = None  # the uploads say how each read happened
        self._x, self._y, self._z = float(start_x), float(start_y), 0.0
        self._battery = float(endurance_s)
        self._t = -math.inf
        self._phase = _Phase.IDLE
        self._route: FlightRoute | None = None
        self._next_wp = 0  # first waypoint of the route not yet finished
        self._queue: list[int] = []  # sensors still to hello at the current waypoint
        self._reading: _Reading | None = None
        self._collected: list[int] = []
        self._missed: dict[int, str] = {}
        self._detail = ""
        self._link_ok = True
        self._pending_faults: list[tuple[float, Callable[[], None]]] = []
        self._recalled = False  # return_to_dock was called: no further sortie

    # -- VehicleBackend -------------------------------------------------------------------

    def load_route(self, route: FlightRoute, now: float) -> None:
        """Take ``route``; in flight, fly from here to its first waypoint (or climb back first
        when already descending). A vehicle that landed without being recalled takes a route with
        waypoints as a campaign's next sortie (recharged on the dock, waiting for :meth:`start`);
        a recalled or failed vehicle denies the route."""
        self._advance(now)
        if not self._link_ok:
            return
        if self._phase is _Phase.LANDED and route.waypoints and not self._recalled:
            self._battery = self.endurance_s  # landed at the end of its route: recharged, the next sortie
            self._collected, self._missed, self._detail = [], {}, ""
            self._enter(_Phase.IDLE)
        if self._phase in (_Phase.LANDED, _Phase.FAILED):
            self._detail = f"route {route.plan_id} denied: vehicle {_STATE[self._phase].name}"
            for wp in route.waypoints:
                for sid in wp.sensor_ids:
                    if sid not in self._collected:
                        self._missed[sid] = self._detail
            return
        if self._reading is not None:
            self._end_reading(f"interrupted by route {route.plan_id}")
        self._route = route
        self._next_wp = 0
        self._queue = []
        self._detail = ""
        for wp in route.waypoints:
            for sid in wp.sensor_ids:
                self._missed.pop(sid, None)
        if self._phase is _Phase.DESCEND:
            self._enter(_Phase.CLIMB)
        elif self._phase in (_Phase.TRANSIT, _Phase.HOVER, _Phase.HOME):
            self._fly_on()

    def confirm_swap(self) -> str:
        """Nothing to confirm: the simulated vehicle recharges on the dock by itself."""
        raise ValueError(f"{self.uav_id} is simulated: it recharges on the dock by itself, no swap to confirm")

    def start(self, now: float) -> None:
        """Take off (from IDLE, with a route loaded) and schedule the injected faults."""
        self._advance(now)
        if self._phase is not _Phase.IDLE:
            return
        if self._route is None:
            self._detail = "start denied: no route loaded"
            return
        self._detail = ""
        f = self.faults
        self._pending_faults = sorted(
            (
                (now + at, apply)
                for at, apply in (
                    (f.fail_at_s, self._fail_fault),
                    (f.battery_fault_at_s, self._battery_fault),
                    (f.link_lost_at_s, self._link_fault),
                )
                if at is not None
            ),
            key=lambda e: e[0],
        )
        self._enter(_Phase.CLIMB)

    def step(self, now: float) -> VehicleStatus:
        """Advance the simulation to ``now`` and report the status."""
        self._advance(now)
        return self._status()

    def return_to_dock(self, now: float, reason: str) -> None:
        """Give up the rest of the route (its sensors are reported missed with ``reason``)."""
        self._advance(now)
        if not self._link_ok:
            return
        self._recalled = True
        if self._phase is _Phase.IDLE:
            self._abandon_rest(reason)
            self._detail = reason
            self._enter(_Phase.LANDED)
        elif self._phase in (_Phase.CLIMB, _Phase.TRANSIT, _Phase.HOVER):
            self._go_home(reason)

    def close(self) -> None:
        """Nothing to release."""

    def hold(self, now: float) -> VehicleStatus:
        """Let simulated time run to ``now`` with the vehicle standing still: no flight, no
        drain, an upload in progress paused (the simulated vehicle lives in its proxy's process:
        while that is stopped, dead or re-reading its route, so is the vehicle); then report."""
        self._t = max(self._t, now)
        return self._status()

    def resume(self, now: float) -> None:
        """End a :meth:`hold`: nothing to do, the next :meth:`step` flies on."""

    def update_sensor(self, sensor: SimulatedSensor) -> None:
        """The simulated field follows the planner's network (:meth:`.SensorField.update`)."""
        self.field.update(sensor)

    def reattach(self, snapshot: dict | None, route: FlightRoute | None, started: bool,
                 read: Sequence[int], now: float) -> bool:
        """Put back the last :meth:`snapshot` (the route and reads are in it); True: the vehicle,
        living in its proxy's process, stood still while that was down. Without one, nothing."""
        if snapshot is None:
            return False
        self.restore(snapshot)
        return True

    def snapshot(self) -> dict:
        """The vehicle's state as JSON-ready data (see :meth:`restore`)."""
        return {
            "x": self._x, "y": self._y, "z": self._z, "battery": self._battery,
            "t": self._t if math.isfinite(self._t) else None,
            "phase": self._phase.name, "route": None if self._route is None else route_to_data(self._route),
            "next_wp": self._next_wp, "queue": list(self._queue),
            "reading": None if self._reading is None else asdict(self._reading),
            "collected": list(self._collected), "missed": {str(k): v for k, v in self._missed.items()},
            "detail": self._detail, "link_ok": self._link_ok,
            "faults": [[at, apply.__name__] for at, apply in self._pending_faults],
            "transitions": [[t, int(state)] for t, state in self.transitions],
            "uploads": [asdict(u) for u in self.uploads], "recalled": self._recalled,
        }

    def restore(self, snap: dict) -> None:
        """Put back a :meth:`snapshot` of this vehicle (its read sensors are empty again)."""
        self._x, self._y, self._z = snap["x"], snap["y"], snap["z"]
        self._battery, self._t = snap["battery"], -math.inf if snap["t"] is None else snap["t"]
        self._phase = _Phase[snap["phase"]]
        self._route = None if snap["route"] is None else route_from_data(snap["route"])
        self._next_wp, self._queue = snap["next_wp"], list(snap["queue"])
        self._reading = None if snap["reading"] is None else _Reading(**snap["reading"])
        self._collected = list(snap["collected"])
        self._missed = {int(k): v for k, v in snap["missed"].items()}
        self._detail, self._link_ok = snap["detail"], snap["link_ok"]
        self._pending_faults = [(at, getattr(self, name)) for at, name in snap["faults"]]
        self.transitions = [(t, VehicleState(state)) for t, state in snap["transitions"]]
        self.uploads = [Upload(**u) for u in snap["uploads"]]
        self._recalled = bool(snap.get("recalled", False))
        for sid in self._collected:
            if sid in self.field:  # a sensor added at run time joins again with the network
                self.field.collect(sid)

    @property
    def link_ok(self) -> bool:
        """False once the link is lost: the node must stop publishing this vehicle's status."""
        return self._link_ok

    # -- simulation -----------------------------------------------------------------------

    def _advance(self, now: float) -> None:
        """Integrate up to ``now``, applying each injected fault at its time."""
        while self._pending_faults and self._pending_faults[0][0] <= now:
            at, apply = self._pending_faults.pop(0)
            self._run_until(at)
            apply()
        self._run_until(now)

    def _run_until(self, target: float) -> None:
        """Integrate event by event up to ``target``, firing the events due at ``target``."""
        while self._phase in _AIRBORNE:
            left = max(0.0, target - self._t)
            dt, fire = min(self._events(), key=lambda e: e[0])
            if dt > left:
                self._integrate(left)
                self._t = max(self._t, target)
                return
            self._integrate(dt)
            self._t += dt
            fire()
        self._t = max(self._t, target)

    def _events(self) -> list[tuple[float, Callable[[], None]]]:
        """(time from now, handler) of the next events of the current phase; earlier wins ties."""
        p = self._phase
        if p is _Phase.CLIMB:
            events = [(self._vertical_s(self._altitude - self._z), self._climbed)]
        elif p is _Phase.TRANSIT:
            wp = self._route.waypoints[self._next_wp]
            events = [(math.hypot(wp.x - self._x, wp.y - self._y) / self.speed, self._arrived),
                      (self._reserve_crossing(wp.x, wp.y), lambda: self._go_home(RESERVE_REACHED))]
        elif p is _Phase.HOVER:
            events = [(self._reading.left_s, self._read_done),
                      (self._reserve_left(), lambda: self._go_home(RESERVE_REACHED))]
        elif p is _Phase.HOME:
            d = math.hypot(self._route.dock_x - self._x, self._route.dock_y - self._y)
            events = [(d / self.speed, self._at_dock)]
        else:
            events = [(self._vertical_s(self._z), self._touched_down)]
        # a landing that uses the last of the battery is a landing: depletion loses exact ties
        events.append((self._battery + DEPLETION_SLACK_S, self._depleted))
        return events

    def _integrate(self, dt: float) -> None:
        """Move and drain the battery for ``dt`` seconds within the current phase."""
        if dt <= 0:
            return
        self._battery -= dt
        p = self._phase
        if p is _Phase.CLIMB:
            self._z = min(self._altitude, self._z + self._altitude * dt / self.half_t0)
        elif p is _Phase.DESCEND:
            self._z = max(0.0, self._z - self._altitude * dt / self.half_t0)
        elif p is _Phase.HOVER:
            self._reading.left_s -= dt
        else:
            if p is _Phase.TRANSIT:
                wp = self._route.waypoints[self._next_wp]
                tx, ty = wp.x, wp.y
            else:
                tx, ty = self._route.dock_x, self._route.dock_y
            d = math.hypot(tx - self._x, ty - self._y)
            frac = min(1.0, self.speed * dt / d) if d > 0 else 1.0
            self._x += (tx - self._x) * frac
            self._y += (ty - self._y) * frac

    @property
    def _altitude(self) -> float:
        return self._route.altitude_m

    def _vertical_s(self, dz: float) -> float:
        """Time to climb or descend ``dz`` metres (a full climb takes half of t0)."""
        return self.half_t0 * dz / self._altitude if self._altitude > 0 else 0.0

    def _reserve_margin(self) -> float:
        """Battery (s) left beyond flying to the dock, landing and the reserve, from here."""
        d = math.hypot(self._route.dock_x - self._x, self._route.dock_y - self._y)
        return self._battery - d / self.speed - self._vertical_s(self._z) - self.reserve_s

    def _reserve_left(self) -> float:
        """Time until the reserve margin reaches zero while hovering."""
        margin = self._reserve_margin()
        return 0.0 if margin <= RESERVE_TOLERANCE_S else margin

    def _reserve_crossing(self, tx: float, ty: float) -> float:
        """Time until the reserve margin reaches zero while flying straight toward (tx, ty)."""
        if self._reserve_margin() <= RESERVE_TOLERANCE_S:
            return 0.0
        d = math.hypot(tx - self._x, ty - self._y)
        if d == 0:
            return math.inf
        s = self.speed
        a = self._battery - self._vertical_s(self._z) - self.reserve_s
        dx, dy = self._x - self._route.dock_x, self._y - self._route.dock_y
        ud = ((tx - self._x) * dx + (ty - self._y) * dy) / d
        # s(a - t) = |d0 + u s t|  (squared, the t^2 terms cancel; the margin is monotone)
        return max(0.0, (s * s * a * a - dx * dx - dy * dy) / (2 * s * (s * a + ud)))

    # -- events ---------------------------------------------------------------------------

    def _enter(self, phase: _Phase) -> None:
        self._phase = phase
        if not self.transitions or self.transitions[-1][1] != _STATE[phase]:
            self.transitions.append((self._t, _STATE[phase]))

    def _climbed(self) -> None:
        self._z = self._altitude
        self._fly_on()

    def _fly_on(self) -> None:
        """Head for the next unfinished waypoint, or home when the route is done."""
        if self._next_wp < len(self._route.waypoints):
            self._enter(_Phase.TRANSIT)
        else:
            self._go_home("route complete")

    def _arrived(self) -> None:
        wp = self._route.waypoints[self._next_wp]
        self._x, self._y = wp.x, wp.y
        if wp.pass_through:  # a turn point around a no-fly zone: fly on, still en route
            self._next_wp += 1
            self._fly_on()
            return
        self._queue = [sid for sid in wp.sensor_ids if sid not in self._collected]
        self._enter(_Phase.HOVER)
        self._hello_next()

    def _hello_next(self) -> None:
        """Say hello to the next sensor of this waypoint, or leave when all are done."""
        if not self._queue:
            self._reading = None
            self._next_wp += 1
            self._fly_on()
            return
        sid = self._queue.pop(0)
        if self.field.hello(sid, self._x, self._y) is None:
            hello_s = self.field.hello_s
            self._reading = _Reading(sid, hello_s, hello_s, self.field.refusal(sid, self._x, self._y))
        else:
            upload_s = self.field.upload_time(sid)
            self._reading = _Reading(sid, upload_s, upload_s, None)

    def _read_done(self) -> None:
        r = self._reading
        if r.refusal is None:
            data = self.field.collect(r.sensor_id)
            self._collected.append(r.sensor_id)
            self._missed.pop(r.sensor_id, None)
            self.uploads.append(Upload(self._t, r.sensor_id, True, data, r.duration_s))
        else:
            self._missed[r.sensor_id] = r.refusal
            self.uploads.append(Upload(self._t, r.sensor_id, False, 0.0, r.duration_s, r.refusal))
        self._hello_next()

    def _end_reading(self, reason: str) -> None:
        """Abort the hello/upload in progress (the sensor keeps its data)."""
        r = self._reading
        self.uploads.append(Upload(self._t, r.sensor_id, False, 0.0, r.duration_s - r.left_s, reason))
        self._reading = None

    def _go_home(self, reason: str) -> None:
        self._abandon_rest(reason)
        self._detail = reason
        self._next_wp = len(self._route.waypoints)
        self._queue = []
        self._enter(_Phase.HOME)

    def _at_dock(self) -> None:
        self._x, self._y = self._route.dock_x, self._route.dock_y
        self._enter(_Phase.DESCEND)

    def _touched_down(self) -> None:
        self._z = 0.0
        self._enter(_Phase.LANDED)

    def _depleted(self) -> None:
        self._battery = 0.0
        self._stop("battery depleted")

    def _stop(self, reason: str) -> None:
        self._abandon_rest(reason)
        self._detail = reason
        self._queue = []
        self._enter(_Phase.FAILED)

    def _abandon_rest(self, reason: str) -> None:
        """Report every unread sensor of the unfinished waypoints missed (keeping earlier reasons)."""
        if self._route is None:
            return
        if self._reading is not None:
            self._missed[self._reading.sensor_id] = reason
            self._end_reading(reason)
        for wp in self._route.waypoints[self._next_wp:]:
            for sid in wp.sensor_ids:
                if sid not in self._collected:
                    self._missed.setdefault(sid, reason)

    # -- faults ---------------------------------------------------------------------------

    def _fail_fault(self) -> None:
        if self._phase in _AIRBORNE:
            self._stop(f"failure injected at {self.faults.fail_at_s:.1f} s")

    def _battery_fault(self) -> None:
        if self._phase in _AIRBORNE:
            drop = self.faults.battery_fault_drop_pct / 100 * self.endurance_s
            self._battery = max(0.0, self._battery - drop)

    def _link_fault(self) -> None:
        self._link_ok = False

    # -- status ---------------------------------------------------------------------------

    def _status(self) -> VehicleStatus:
        lat, lon = self._lat_lon()
        flying = self._phase in (_Phase.TRANSIT, _Phase.HOVER)
        return VehicleStatus(
            uav_id=self.uav_id,
            state=_STATE[self._phase],
            x=self._x,
            y=self._y,
            z=self._z,
            lat=lat,
            lon=lon,
            battery_s=max(0.0, self._battery),
            battery_pct=self._battery / self.endurance_s * 100,
            current_waypoint=self._next_wp if flying else -1,
            collected=list(self._collected),
            missed=dict(self._missed),
            detail=self._detail if self._link_ok else LINK_LOST,
            plan_id=self._route.plan_id if self._route is not None else None,
        )

    def _lat_lon(self) -> tuple[float, float]:
        if self.origin is not None:
            lat, lon, _ = pymap3d.enu2geodetic(self._x, self._y, self._z, *self.origin)
        elif self._route is not None:
            r = self._route
            lat, lon, _ = pymap3d.enu2geodetic(
                self._x - r.dock_x, self._y - r.dock_y, self._z, r.dock_lat, r.dock_lon, 0.0
            )
        else:
            return math.nan, math.nan
        return float(lat), float(lon)
