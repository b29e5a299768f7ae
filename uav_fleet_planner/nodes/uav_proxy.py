"""uav_proxy: one UAV on the ROS graph, flying its routes on a simulated or MAVLink vehicle.

Run one per UAV, in namespace ``/<uav_id>`` (its topics are absolute, ``/<uav_id>/...``)::

    uav_proxy --ros-args -r __ns:=/uav_1 -p uav_id:=uav_1 -p backend:=sim -p use_sim_time:=true

Subscribes ``/<uav_id>/route`` (uav_fleet_msgs/Route, latched). A route for another UAV, a
malformed one, or one whose plan_id is not newer than the current is logged and ignored. The
first route is loaded and the vehicle takes off (an empty first route keeps it on the ground);
later routes are loaded in flight (re-plan). Before the clock has started (``use_sim_time``
and no /clock yet) routes wait, so fault times count from a real take-off time.

Publishes at ``status_rate_hz`` of wall time (a steady-clock timer, so a fast /clock does
not flood): ``/<uav_id>/status`` (UavStatus), ``/<uav_id>/pose`` (PoseStamped, frame "map"),
``/<uav_id>/battery`` (BatteryState), and for each hello/upload the backend finished
``/<uav_id>/sensor_hello`` (SensorHello) then ``/<uav_id>/sensor_data`` (SensorData). Once the
backend's link is lost it publishes nothing more (the coordinator detects the silence). After
LANDED it keeps publishing the final status for late listeners; a sim vehicle that landed at
the end of its route takes a new route with waypoints as a campaign's next sortie (recharged).
It follows ``/fleet/network`` for what a sim vehicle's sensors hold.

The backend's ``now`` is the node clock in seconds (it follows /clock with ``use_sim_time``).

Its state (the route, what it has published, and a sim vehicle's whole state) is committed to
its mission store before each status is published; restarted, it carries on. After a stall (a
gap of more than ``stall_s`` wall seconds between its timer ticks: SIGSTOP, a restart; for a
MAVLink vehicle, a restart after more than ``stall_s`` down) the
vehicle holds until a route message has been read since (at most ``stall_hold_s``, and while the
clock has not started), so that a re-plan made meanwhile takes effect before it reads a sensor
given to someone else: a sim vehicle (it lives in this process) has stood still and stands on; a
MAVLink vehicle, which flew on, is put in a hold mode, and what it passed meanwhile is reported
not read (``backends.mavlink.STALL_REASON``). ``/diagnostics``: the node and the UAV link.
With ``key_file`` set, statuses, hellos and upload reports carry an authentication tag (:mod:`.auth`).
"""

from __future__ import annotations

import math
import sys
import time
from functools import partial

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, Quaternion
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import BatteryState

from uav_fleet_msgs.msg import Route, SensorData, SensorHello, SensorNetwork, UavStatus

from ..backends.base import VehicleBackend
from ..core.vehicle import TERMINAL_STATES, FlightRoute, VehicleState, VehicleStatus, route_from_data, route_to_data
from ..backends.outcomes import UploadOutcomes
from ..backends.sim import Faults, SimBackend
from ..core.errors import ConfigError
from ..core.default_scenario import DEFAULT_SCENARIO_PATH, DEFAULT_SEED, default_scenario, load_default_scenario
from ..core.scenario import Scenario, ScenarioError, Uav, load_scenario
from ..backends.sensor_field import SensorField, SimulatedSensor
from ..mission_store import StoreError
from . import interfaces as itf
from .diagnostics import ERROR, OK, WARN, Diagnostics
from .interfaces import LATCHED, STREAM, flight_route, header, point, proxy_topic, status_msg
from .auth import PARAMETERS as AUTH_PARAMETERS, MessageAuth
from .parameters import Param, declare
from .sim_time import ClockWatch
from .state import close_node_store, open_node_store

BACKENDS = ("sim", "mavlink")
#: States in which the battery is being drained by flight.
_AIRBORNE = frozenset({VehicleState.TAKING_OFF, VehicleState.EN_ROUTE, VehicleState.COLLECTING,
                       VehicleState.RETURNING})
_UINT32_MAX = 2**32 - 1


class ProxyConfigError(ConfigError):
    """The node's parameters cannot be used (unknown uav_id, backend, scenario...)."""


def stamp_of(t: float) -> Time:
    """A builtin_interfaces/Time of ``t`` seconds (clamped at 0)."""
    ns = max(0, int(round(t * 1e9)))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def sim_backend(scenario: Scenario, uav: Uav, faults: Faults) -> SimBackend:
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


def battery_msg(status: VehicleStatus, stamp: Time, frame_id: str) -> BatteryState:
    """sensor_msgs/BatteryState of a status: percentage 0..1, unmeasured quantities NaN."""
    nan = math.nan
    pct = status.battery_pct / 100.0 if math.isfinite(status.battery_pct) else nan
    return BatteryState(
        header=header(stamp, frame_id), voltage=nan, temperature=nan, current=nan, charge=nan,
        capacity=nan, design_capacity=nan, percentage=min(1.0, max(0.0, pct)) if math.isfinite(pct) else nan,
        power_supply_status=(BatteryState.POWER_SUPPLY_STATUS_DISCHARGING if status.state in _AIRBORNE
                             else BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING),
        power_supply_health=BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN,
        power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN, present=True,
    )


class UavProxyNode(Node):
    """Bridges one UAV's route and status topics to a :class:`~..backends.base.VehicleBackend`.

    Raises :class:`ProxyConfigError` on unusable parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__("uav_proxy", **kwargs)
        try:
            self._configure()
        except Exception:
            self.destroy_node()
            raise

    def _configure(self) -> None:
        try:
            self._declare_and_check()
        except (ScenarioError, StoreError) as exc:
            raise ProxyConfigError(str(exc)) from None
        except ParameterException as exc:  # its message quotes the value: keep the key out of it
            raise ProxyConfigError("bad parameter signing_key" if "signing_key" in str(exc) else str(exc)) from None

    PARAMETERS = (
        Param("uav_id", "", "Id of the UAV in the scenario; empty = the last token of the node's namespace"),
        Param("backend", "sim", "Vehicle backend", choices=BACKENDS),
        Param("scenario_file", "", "Scenario YAML; empty = the built-in default"),
        Param("status_rate_hz", 10.0, "Status publication rate (Hz, wall clock)", 0.1, 1000.0),
        Param("fail_at_s", -1.0, "sim: vehicle failure, s after take-off (negative = off)", -1.0e9, 1.0e9),
        Param("battery_fault_at_s", -1.0, "sim: sudden battery drop, s after take-off (negative = off)",
              -1.0e9, 1.0e9),
        Param("battery_fault_drop_pct", 50.0, "sim: percentage points of endurance the battery fault drops",
              0.0, 100.0),
        Param("link_lost_at_s", -1.0, "sim: link loss, s after take-off (negative = off)", -1.0e9, 1.0e9),
        Param("connection", "", "mavlink: pymavlink connection string, e.g. udpin:127.0.0.1:14550"),
        Param("target_system", 1, "mavlink: system id of the vehicle", 1, 255),
        Param("target_component", 1, "mavlink: component id of the autopilot", 0, 255),
        Param("autopilot", "ardupilot", "mavlink: autopilot flavour", choices=("ardupilot", "px4")),
        Param("heartbeat_timeout_s", 3.0, "mavlink: no HEARTBEAT for this long -> LOST (s)", 0.1, 600.0),
        Param("connect_timeout_s", 60.0, "mavlink: no HEARTBEAT at all this long after start-up -> LOST (s)",
              0.1, 86400.0),
        Param("battery_capacity_s", -1.0, "mavlink: flight endurance of a full pack in vehicle seconds, until the "
              "observed drain is known; negative = the scenario's endurance_s", -1.0, 1.0e6),
        Param("stall_s", 2.0, "Wall seconds between timer ticks that count as a stall", 0.01, 3600.0),
        Param("stall_hold_s", 5.0, "After a stall or restart, longest hold (wall s) until a route message has "
              "been read", 0.0, 3600.0),
    ) + AUTH_PARAMETERS

    def _declare_and_check(self) -> None:
        values = declare(self, self.PARAMETERS)
        self.declare_parameter("signing_key", "", ParameterDescriptor(
            description="mavlink: MAVLink 2 signing secret; empty = unsigned (never logged)", read_only=True,
            dynamic_typing=True))  # a numeric secret from a YAML file stays usable
        uav_id = values["uav_id"] or self.get_namespace().rstrip("/").rsplit("/", 1)[-1]
        backend, scenario_file, rate = values["backend"], values["scenario_file"], values["status_rate_hz"]
        self.stall_s, self.stall_hold_s = values["stall_s"], values["stall_hold_s"]
        if not uav_id:
            raise ProxyConfigError("parameter uav_id is required (or run the proxy in namespace /<uav_id>)")
        scenario = load_scenario(scenario_file) if scenario_file else self._default_scenario()
        known = [u.id for u in scenario.uavs]
        if uav_id not in known:
            raise ProxyConfigError(
                f"uav_id {uav_id!r} is not in scenario {scenario.name!r} (known: {', '.join(known)})")
        self.uav_id = uav_id
        self.scenario = scenario
        self.uav = scenario.uav(uav_id)
        self.backend: VehicleBackend = self._make_backend(backend)

        self._route: FlightRoute | None = None  # the route loaded on the backend
        self._pending: FlightRoute | None = None  # accepted, waiting for the clock to start
        self._started = False
        self._cp_of: dict[int, int] = {}  # sensor id -> cp id of the latest route visiting it
        self.outcomes = UploadOutcomes({s.id: s.data_bytes for s in scenario.sensors})
        self._silent = self._failed = False
        self._battery_frame = f"{uav_id}/base_link"
        self.store = open_node_store(self)
        self._hold_since: float | None = None  # wall time a hold after a stall began
        self._route_heard: float | None = None  # wall time of the latest route message for this UAV
        self._stall_began = 0.0  # wall time of the last tick before the stall being held out
        self._last_tick: float | None = None
        self._restore()
        self.diagnostics = Diagnostics(self)
        self.auth = MessageAuth(self)
        self.clock_watch = ClockWatch(self)

        topic = partial(proxy_topic, self.get_namespace(), uav_id)
        self.status_pub = self.create_publisher(UavStatus, topic("status"), STREAM)
        self.pose_pub = self.create_publisher(PoseStamped, topic("pose"), STREAM)
        self.battery_pub = self.create_publisher(BatteryState, topic("battery"), STREAM)
        self.hello_pub = self.create_publisher(SensorHello, topic("sensor_hello"), STREAM)
        self.data_pub = self.create_publisher(SensorData, topic("sensor_data"), STREAM)
        self.route_sub = self.create_subscription(Route, topic("route"), self.on_route, itf.PLANS_IN)
        if isinstance(self.backend, SimBackend):
            self.create_subscription(SensorNetwork, itf.fleet_topic_of_proxy(
                self.get_namespace(), uav_id, itf.FLEET_NETWORK), self.on_network, LATCHED)
        self.timer = self.create_timer(1.0 / rate, self.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"{uav_id}: {backend} backend, scenario {scenario.name!r}, status at {rate:g} Hz on {topic('status')}")

    # -- state on disk ---------------------------------------------------------------------
    def _restore(self) -> None:
        """Carry on from the state an earlier run of this node left (a sim vehicle included)."""
        saved = self.store.get("proxy")
        if saved is None:
            return
        self._route = None if saved["route"] is None else route_from_data(saved["route"])
        self._started = saved["started"]
        self._cp_of = {int(k): v for k, v in saved["cp_of"].items()}
        self.outcomes.restore(saved)
        vehicle = self.store.get("vehicle")
        if vehicle is not None and isinstance(self.backend, SimBackend):
            self.backend.restore(vehicle)
            self._hold_since = self._stall_began = time.monotonic()  # it stood still while this node was down
        elif self._route is not None and not isinstance(self.backend, SimBackend):
            # a real vehicle flew on meanwhile: re-attach (its mission is downloaded and, when it
            # is this route's, adopted at MISSION_CURRENT; otherwise the route goes up again)
            self.backend.restore_reads(self.outcomes.read())
            self.backend.load_route(self._route, self.now_s())
            if self._started:
                self.backend.start(self.now_s())
                down = time.time() - saved.get("saved_at", -math.inf)  # wall clock: across processes
                if down > self.stall_s:  # a stall: held, and what it passed meanwhile is no read
                    self.get_logger().warning(f"{self.uav_id}: down for {down:.1f} s wall; holding until a "
                                              "route message is read")
                    self._hold_since = self._stall_began = time.monotonic()
                    self.backend.hold(self.now_s())
        self.get_logger().info(f"{self.uav_id}: resumed plan {self._route.plan_id if self._route else '-'}")

    def _save(self) -> None:
        """Commit what a restarted node needs to carry on."""
        with self.store.transaction():
            self.store.put("proxy", {
                "route": None if self._route is None else route_to_data(self._route), "started": self._started,
                "cp_of": {str(k): v for k, v in self._cp_of.items()}, "saved_at": time.time(),
                **self.outcomes.to_data()})
            if isinstance(self.backend, SimBackend):
                self.store.put("vehicle", self.backend.snapshot())

    def _holding(self, wall: float) -> bool:
        """Whether the vehicle still holds after a stall: until a route message has been read
        since the stall began (a restarted node's subscription gets the latched one; a stopped
        one, the re-plan made meanwhile; a stale one proves nothing newer is out) and the clock
        runs, at most ``stall_hold_s`` (a stall too short to be re-planned costs that much)."""
        if self._hold_since is None:
            return False
        heard = self._route_heard is not None and self._route_heard >= self._stall_began and self._pending is None
        if self._clock_started() and (heard or wall - self._hold_since >= self.stall_hold_s):
            self.get_logger().info(f"{self.uav_id}: hold after stall ended after {wall - self._hold_since:.1f} s"
                                   + ("" if heard else " without a route message"))
            self._hold_since = None
            self.backend.resume(self.now_s())  # on the route it has
        return self._hold_since is not None

    def _default_scenario(self) -> Scenario:
        """The shipped default scenario; generated from its seed when the file is not installed."""
        if DEFAULT_SCENARIO_PATH.is_file():
            return load_default_scenario()
        self.get_logger().warning(f"{DEFAULT_SCENARIO_PATH} not found: generating the default scenario")
        return default_scenario(DEFAULT_SEED)

    def _make_backend(self, kind: str) -> VehicleBackend:
        def opt(name: str) -> float | None:
            v = float(self.get_parameter(name).value)
            return v if v >= 0 else None

        if kind == "sim":
            faults = Faults(fail_at_s=opt("fail_at_s"), battery_fault_at_s=opt("battery_fault_at_s"),
                            battery_fault_drop_pct=float(self.get_parameter("battery_fault_drop_pct").value),
                            link_lost_at_s=opt("link_lost_at_s"))
            return sim_backend(self.scenario, self.uav, faults)
        from ..backends.mavlink import MavlinkBackend  # pymavlink only when asked for

        g = lambda name: self.get_parameter(name).value  # noqa: E731
        if not g("connection"):
            raise ProxyConfigError("backend mavlink needs the parameter connection")
        key = g("signing_key")
        capacity = float(g("battery_capacity_s"))
        try:
            return MavlinkBackend(
                self.uav.id, g("connection"), target_system=int(g("target_system")),
                target_component=int(g("target_component")), autopilot=g("autopilot"),
                signing_key=str(key) if key not in (None, "") else None,
                heartbeat_timeout_s=float(g("heartbeat_timeout_s")), connect_timeout_s=float(g("connect_timeout_s")),
                battery_capacity_s=capacity if capacity > 0 else self.uav.endurance_s,
                airspace=self.scenario.airspace,
                origin=(self.scenario.origin_lat, self.scenario.origin_lon, self.scenario.origin_alt),
            )
        except ValueError as exc:  # the message names the bad option, never the key
            raise ProxyConfigError(f"mavlink backend: {exc}") from None

    # -- time ------------------------------------------------------------------------------
    def now_s(self) -> float:
        """The node clock in seconds (sim time when ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _clock_started(self) -> bool:
        return self.get_clock().now().nanoseconds > 0

    # -- callbacks -------------------------------------------------------------------------
    def on_route(self, msg: Route) -> None:
        """Validate a route and load it (or hold it until the clock starts)."""
        log = self.get_logger()
        if msg.uav_id == self.uav_id:
            self._route_heard = time.monotonic()
        if msg.uav_id != self.uav_id:
            log.warning(f"ignored a route for {msg.uav_id!r} (plan {msg.plan_id}) on {self.uav_id}'s topic")
            return
        try:
            route = flight_route(msg, altitude_m=self.uav.altitude_m)
        except ValueError as exc:
            log.error(f"rejected malformed route: {exc}")
            return
        newest = self._pending or self._route
        if newest is not None and route.plan_id <= newest.plan_id:
            log.warning(f"ignored route of plan {route.plan_id}: plan {newest.plan_id} is current")
            return
        self._pending = route
        if self._clock_started():
            self._apply_pending()
        else:
            log.info(f"route of plan {route.plan_id} held until the clock starts")

    def on_network(self, msg: SensorNetwork) -> None:
        """The planner's sensor network: a sim vehicle's sensors hold what it says (in a campaign,
        the data waiting at the sortie's launch), die when it says so, and a sensor added at run
        time joins the simulated field."""
        for s in msg.sensors:
            self.backend.field.update(SimulatedSensor(int(s.id), float(s.position.x), float(s.position.y),
                                                      float(s.data_bytes), bool(s.alive)))

    def _note_stall(self, wall: float) -> None:
        """Start a hold when the node has not run for ``stall_s`` (timer or route callback)."""
        if self._last_tick is not None and wall - self._last_tick > self.stall_s and self._started:
            self.get_logger().warning(f"{self.uav_id}: stalled for {wall - self._last_tick:.1f} s wall; "
                                      "holding until a route message is read")
            self._hold_since, self._stall_began = wall, self._last_tick  # a route read since the stall began counts
            self.backend.hold(self.now_s())  # before any step: what a MAVLink vehicle did meanwhile is no read
        self._last_tick = wall

    def _apply_pending(self) -> None:
        self._note_stall(time.monotonic())  # a route read first after a stall: the time stood still
        route, self._pending = self._pending, None
        now = self.now_s()
        if self._hold_since is not None:
            self.backend.hold(now)  # the time since the stall or restart was spent holding, not flying
        if self._started and not route.waypoints:
            state = self.backend.step(now).state
            if state in TERMINAL_STATES:  # e.g. an empty re-plan for a LOST vehicle: nothing to send
                self._route = route
                self.get_logger().info(f"plan {route.plan_id} has nothing for {self.uav_id}, which is "
                                       f"{state.name}: not sent to the vehicle")
                return
        try:
            self.backend.load_route(route, now)
        except ValueError as exc:  # e.g. a route the autopilot's mission format cannot hold
            self.get_logger().error(f"backend rejected route of plan {route.plan_id}: {exc}")
            return
        for wp in route.waypoints:
            for sid in wp.sensor_ids:
                self._cp_of[sid] = wp.cp_id
        self._route = route
        self._hold_since = None  # the newest route is in: no need to hold any longer
        sensors = sum(len(w.sensor_ids) for w in route.waypoints)
        if self._started and route.waypoints and self.backend.step(now).state is VehicleState.IDLE:
            self.backend.start(now)  # landed, recharged and given the next sortie of a campaign
            self.get_logger().info(f"next sortie: plan {route.plan_id}, {len(route.waypoints)} waypoints, "
                                   f"{sensors} sensors")
        elif self._started:
            self.get_logger().info(f"re-planned: plan {route.plan_id}, {len(route.waypoints)} waypoints")
        elif route.waypoints:
            self.backend.start(now)
            self._started = True
            self.get_logger().info(
                f"taking off: plan {route.plan_id}, {len(route.waypoints)} waypoints, {sensors} sensors")
        else:
            self.get_logger().info(f"plan {route.plan_id} has nothing for {self.uav_id}: staying on the ground")

    def on_timer(self) -> None:
        """Step the backend to the node clock and publish status, pose, battery and uploads."""
        wall = time.monotonic()
        self._note_stall(wall)
        if self._pending is not None and self._clock_started():
            self._apply_pending()
        now = self.now_s()
        holding = self._holding(wall)
        status = self.backend.hold(now) if holding else self.backend.step(now)
        self._save()
        if status.state is VehicleState.FAILED and not self._failed:
            self._failed = True
            self.get_logger().error(f"{self.uav_id}: vehicle FAILED: {status.detail}")
        self._report_health(status, holding)
        if not getattr(self.backend, "link_ok", True):
            if not self._silent:
                self._silent = True
                self.get_logger().warning(f"{self.uav_id}: link lost at t={now:.1f} s, publishing stopped")
            return
        self._silent = False
        stamp = stamp_of(now)
        # the plan the vehicle flies: a route still being uploaded is not yet the vehicle's
        plan_id = status.plan_id if status.plan_id is not None else self._route.plan_id if self._route else 0
        msg = self.auth.sign(status_msg(status, plan_id, stamp))
        self.status_pub.publish(msg)
        self.pose_pub.publish(PoseStamped(header=msg.header, pose=Pose(
            position=point(status.x, status.y, status.z), orientation=Quaternion(w=1.0))))
        self.battery_pub.publish(battery_msg(status, stamp, self._battery_frame))
        if self._publish_uploads(status):
            self._save()  # what was reported, so that a restarted node knows (a MAVLink one: what it read)

    def _report_health(self, status: VehicleStatus, holding: bool) -> None:
        state = status.state.name + (f" ({status.detail})" if status.detail else "")
        plan = self._route.plan_id if self._route is not None else "-"
        level = ERROR if status.state in (VehicleState.FAILED, VehicleState.LOST) else WARN if holding else OK
        self.diagnostics.set(level, f"{state}, plan {plan}, battery {status.battery_s:.0f} s"
                             + (", holding after a stall" if holding else ""), battery_s=round(status.battery_s, 1))
        if not getattr(self.backend, "link_ok", True):
            self.diagnostics.set(ERROR, "link lost", link=self.uav_id)
        elif status.state == VehicleState.LOST:  # the vehicle's MAVLink link, the node still up
            self.diagnostics.set(ERROR, f"link lost ({status.detail})", link=self.uav_id)
        else:
            self.diagnostics.set(OK, "link up", link=self.uav_id)

    def _publish_uploads(self, status: VehicleStatus) -> int:
        """Publish the hello and upload of each outcome not reported yet; returns how many."""
        uploads = self.outcomes.new(self.backend, status, self.now_s())
        for up in uploads:
            cp_id = self._cp_of.get(up.sensor_id, 0)
            self.hello_pub.publish(self.auth.sign(SensorHello(
                header=header(stamp_of(up.t - up.upload_s)), uav_id=self.uav_id, sensor_id=up.sensor_id,
                cp_id=cp_id)))
            self.data_pub.publish(self.auth.sign(SensorData(
                header=header(stamp_of(up.t)), uav_id=self.uav_id, sensor_id=up.sensor_id, ok=bool(up.ok),
                data_bytes=min(_UINT32_MAX, max(0, int(round(up.data_bytes)))), upload_s=float(up.upload_s),
                reason=up.reason)))
            if up.ok:  # one call site per severity: rclpy forbids changing it between calls
                self.get_logger().debug(f"sensor {up.sensor_id} at cp {cp_id}: {int(up.data_bytes)} bytes "
                                        f"in {up.upload_s:.1f} s")
            else:
                self.get_logger().warning(f"sensor {up.sensor_id} at cp {cp_id}: not read ({up.reason})")
        return len(uploads)

    def destroy_node(self) -> None:
        backend = getattr(self, "backend", None)
        if backend is not None:
            backend.close()
            self.backend = None
        close_node_store(self)
        super().destroy_node()


def main(args=None) -> int:
    from .lifecycle import run_node

    return run_node(UavProxyNode, "uav_proxy", (StoreError,), args)


if __name__ == "__main__":
    sys.exit(main())
