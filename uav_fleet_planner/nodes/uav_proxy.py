"""uav_proxy: one UAV on the ROS graph, flying its routes on a simulated or MAVLink vehicle.

Run one per UAV, in namespace ``/<uav_id>`` (its topics are absolute, ``/<uav_id>/...``)::

    uav_proxy --ros-args -r __ns:=/uav_1 -p uav_id:=uav_1 -p backend:=sim -p use_sim_time:=true

Subscribes ``/<uav_id>/route`` (uav_fleet_msgs/Route, latched): a route for another UAV or a
malformed one is logged and ignored, the rest goes to :class:`~..backends.session.VehicleSession`
(stale plans, waiting for the clock, take-off, re-plans, sorties, stalls, holds, restarts), which
drives the backend through :class:`~..backends.base.VehicleBackend` only. Follows ``/fleet/network``
for what the backend's sensors hold. Publishes at ``status_rate_hz`` of wall time (a steady-clock
timer, so a fast /clock does not flood) ``status``, ``pose`` (frame "map") and ``battery``, and per
hello/upload finished ``sensor_hello`` then ``sensor_data``; nothing more once the backend's link
is lost (the coordinator detects the silence); after LANDED, the final status for late listeners.
The backend's ``now`` is the node clock (/clock with ``use_sim_time``). The session's state is
committed to the node's mission store before each status is published. ``~/confirm_swap``
(std_srvs/Trigger): the operator swapped the battery of the vehicle on the dock after a sortie,
which ends its turnaround (a MAVLink vehicle; :mod:`..backends.mavlink`). ``/diagnostics``: the node
and the UAV link. With ``key_file`` set, statuses, hellos and upload reports carry an
authentication tag (:mod:`.auth`).

A status names the plan the vehicle has, not the route the session just loaded (an autopilot's
is its once the upload is verified), and the diagnostics are worded by the session
(:class:`~..backends.session.Health`). Beyond translating and scheduling the node keeps only what
needs ROS: reading its parameters (from which :func:`~..backends.factory.make_backend` builds the
backend; the default scenario generated from its seed when its file is not installed).
"""

from __future__ import annotations

import sys
import time
from functools import partial

from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import BatteryState
from std_srvs.srv import Trigger

from uav_fleet_msgs.msg import Route, SensorData, SensorHello, SensorNetwork, UavStatus

from ..backends.base import VehicleBackend
from ..backends.factory import BACKENDS, make_backend
from ..backends.sensor_field import SimulatedSensor
from ..backends.session import VehicleSession
from ..core.default_scenario import DEFAULT_SCENARIO_PATH, DEFAULT_SEED, default_scenario, load_default_scenario
from ..core.errors import ConfigError
from ..core.scenario import Scenario, ScenarioError, load_scenario
from ..core.vehicle import VehicleStatus
from ..mission_store import StoreError
from . import interfaces as itf
from .auth import PARAMETERS as AUTH_PARAMETERS, MessageAuth
from .diagnostics import LEVELS, Diagnostics
from .interfaces import (
    LATCHED, STREAM, battery_msg, flight_route, pose, proxy_topic, stamp_of, status_msg, upload_msgs)
from .parameters import Param, declare
from .sim_time import ClockWatch
from .state import STATE_PARAMETERS, close_node_store, open_node_store


class ProxyConfigError(ConfigError):
    """The node's parameters cannot be used (unknown uav_id, backend, scenario...)."""


class UavProxyNode(Node):
    """Bridges one UAV's route and status topics to a :class:`~..backends.session.VehicleSession`.

    Raises :class:`ProxyConfigError` on unusable parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__("uav_proxy", **kwargs)
        self.backend: VehicleBackend | None = None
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

    STATE_PARAMETERS = STATE_PARAMETERS  # declared by open_node_store (--help lists them)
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
        Param("turnaround_battery_pct", 95.0, "mavlink: after a sortie, ready again once the battery is back at this "
              "percentage (a charging pad); a swap or ~/confirm_swap also ends the turnaround", 0.0, 100.0),
        Param("turnaround_timeout_s", 900.0, "mavlink: not ready this long (wall s) after the next sortie's route "
              "arrived -> FAILED, dropped from that sortie", 1.0, 86400.0),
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
        try:
            self.backend = make_backend(backend, scenario, self.uav, {**values, "signing_key": self.get_parameter(
                "signing_key").value})
        except ValueError as exc:
            raise ProxyConfigError(str(exc)) from None
        self.session = VehicleSession(uav_id, self.backend, {s.id: s.data_bytes for s in scenario.sensors},
                                      values["stall_s"], values["stall_hold_s"], self.get_logger())
        self._battery_frame = f"{uav_id}/base_link"
        self.store = open_node_store(self)
        self.session.restore(self.store, self.now_s(), time.monotonic(), time.time())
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
        self.create_subscription(SensorNetwork, itf.fleet_topic_of_proxy(
            self.get_namespace(), uav_id, itf.FLEET_NETWORK), self.on_network, LATCHED)
        self.create_service(Trigger, "~/confirm_swap", self.on_confirm_swap)
        self.timer = self.create_timer(1.0 / rate, self.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"{uav_id}: {backend} backend, scenario {scenario.name!r}, status at {rate:g} Hz on {topic('status')}")

    def _default_scenario(self) -> Scenario:
        """The shipped default scenario; generated from its seed when the file is not installed."""
        if DEFAULT_SCENARIO_PATH.is_file():
            return load_default_scenario()
        self.get_logger().warning(f"{DEFAULT_SCENARIO_PATH} not found: generating the default scenario")
        return default_scenario(DEFAULT_SEED)

    def now_s(self) -> float:
        """The node clock in seconds (sim time when ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _clock_started(self) -> bool:
        return self.get_clock().now().nanoseconds > 0

    # -- callbacks -------------------------------------------------------------------------
    def on_route(self, msg: Route) -> None:
        """Validate a route and hand it to the session."""
        if msg.uav_id != self.uav_id:
            self.get_logger().warning(f"ignored a route for {msg.uav_id!r} (plan {msg.plan_id}) on {self.uav_id}'s topic")
            return
        wall = time.monotonic()
        self.session.heard_route(wall)
        try:
            route = flight_route(msg, altitude_m=self.uav.altitude_m)
        except ValueError as exc:
            self.get_logger().error(f"rejected malformed route: {exc}")
            return
        self.session.offer(route, self.now_s(), wall, self._clock_started())

    def on_confirm_swap(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``~/confirm_swap``: the operator swapped the battery of the vehicle on the dock."""
        response.success, response.message = self.session.confirm_swap()
        return response

    def on_network(self, msg: SensorNetwork) -> None:
        """The planner's sensor network, sensor by sensor, to the backend."""
        for s in msg.sensors:
            self.backend.update_sensor(SimulatedSensor(int(s.id), float(s.position.x), float(s.position.y),
                                                       float(s.data_bytes), bool(s.alive)))

    def on_timer(self) -> None:
        """Tick the session at the node clock and publish status, pose, battery and uploads."""
        now = self.now_s()
        tick = self.session.tick(now, time.monotonic(), self._clock_started())
        status, health = tick.status, tick.health
        self.session.save(self.store, time.time())
        self.diagnostics.set(LEVELS[health.level], health.message, battery_s=round(status.battery_s, 1))
        self.diagnostics.set(LEVELS[health.link_level], health.link_message, link=self.uav_id)
        if not tick.publish:
            return
        stamp = stamp_of(now)
        msg = self.auth.sign(status_msg(status, tick.plan_id, stamp))
        self.status_pub.publish(msg)
        self.pose_pub.publish(PoseStamped(header=msg.header, pose=pose(status.x, status.y, status.z)))
        self.battery_pub.publish(battery_msg(status, stamp, self._battery_frame))
        if self._publish_uploads(status, now):
            self.session.save(self.store, time.time())  # what was reported (a MAVLink vehicle: what it read)

    def _publish_uploads(self, status: VehicleStatus, now: float) -> int:
        """Publish the hello and upload of each outcome not reported yet; returns how many."""
        uploads = self.session.uploads(status, now)
        for up, cp_id in uploads:
            hello, data = upload_msgs(self.uav_id, up, cp_id)
            self.hello_pub.publish(self.auth.sign(hello))
            self.data_pub.publish(self.auth.sign(data))
        return len(uploads)

    def destroy_node(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None
        close_node_store(self)
        super().destroy_node()


def main(args=None) -> int:
    from .lifecycle import run_node

    return run_node(UavProxyNode, "uav_proxy", (StoreError,), args)


if __name__ == "__main__":
    sys.exit(main())
