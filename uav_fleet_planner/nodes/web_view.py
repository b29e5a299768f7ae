"""web_view node: the fleet live in a browser (``http://127.0.0.1:8080/`` by default).

Subscribes to ``/fleet/plan``, ``/fleet/network``, ``/fleet/progress``, every ``/<uav_id>/route``,
``/<uav_id>/status`` and ``/<uav_id>/battery``, ``/diagnostics``, ``/rosout`` (WARN and worse:
refusals, ignored input) and ``/fleet/campaign`` once it appears; keeps the page's state in a
:class:`~uav_fleet_planner.web.view.FleetView` and pushes what changed ``frame_rate_hz`` times a
second to every page over a WebSocket (:class:`~uav_fleet_planner.web.server.PushServer`, its
own thread: a slow or vanished page never slows the callbacks).
"""

from __future__ import annotations

import importlib
import json
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import IntegerRange, FloatingPointRange, Log, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import BatteryState

from uav_fleet_msgs.msg import FleetPlan, MissionProgress, Route, SensorNetwork, UavStatus

from ..core.default_scenario import load_default_scenario
from ..core.scenario import ScenarioError, load_scenario
from ..web.server import LOOPBACK, PushServer, WebViewError
from ..web.view import FleetView, flatten
from . import interfaces as itf
from .diagnostics import OK, WARN, Diagnostics

CAMPAIGN_TOPIC = "/fleet/campaign"
#: Frames dropped within this many wall seconds make the node's diagnostic a WARN.
DROP_WARN_S = 10.0


def _compact(frame: dict) -> str:
    return json.dumps(frame, separators=(",", ":"))


class WebViewNode(Node):
    """Serves the operator page and feeds it the fleet's topics."""

    def __init__(self, **kwargs) -> None:
        super().__init__("web_view", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("host", "127.0.0.1", d(
            description="Address the page is served on; anything but loopback exposes it to the network",
            read_only=True))
        self.declare_parameter("port", 8080, d(description="TCP port of the page; 0 = any free port",
                                               integer_range=[IntegerRange(from_value=0, to_value=65535, step=1)],
                                               read_only=True))
        self.declare_parameter("scenario_file", "", d(description="Scenario YAML (map bounds, UAV ids); empty = "
                                                                  "built-in default", read_only=True))
        self.declare_parameter("frame_rate_hz", 5.0, d(
            description="Wall-clock rate at which changes are pushed to the pages",
            floating_point_range=[FloatingPointRange(from_value=0.5, to_value=50.0, step=0.0)], read_only=True))
        self.declare_parameter("client_queue", 16, d(
            description="Frames queued per page before frames for it are dropped (it then gets a snapshot)",
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)], read_only=True))
        path = self.get_parameter("scenario_file").value
        scenario = load_scenario(path) if path else load_default_scenario()
        self.view = FleetView(scenario)
        host = self.get_parameter("host").value
        if host not in LOOPBACK:
            self.get_logger().warning(f"host {host!r} is not loopback: the page is reachable from other machines")
        self.server = PushServer(host, int(self.get_parameter("port").value),
                                 int(self.get_parameter("client_queue").value), warn=self.get_logger().warning,
                                 info=self.get_logger().info)
        self.server.start()
        self.url = self.server.url
        self.get_logger().info(f"operator page at {self.url}")

        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.view.on_plan, itf.LATCHED)
        self.create_subscription(SensorNetwork, itf.FLEET_NETWORK, self.view.on_network, itf.LATCHED)
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.view.on_progress, itf.LATCHED)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.view.on_diagnostics, itf.STREAM)
        self.create_subscription(Log, "/rosout", self.on_log, itf.STREAM)
        for u in scenario.uavs:
            self.create_subscription(Route, itf.uav_topic(u.id, "route"), self.view.on_route, itf.LATCHED)
            self.create_subscription(UavStatus, itf.uav_topic(u.id, "status"), self.view.on_status, itf.STREAM)
            self.create_subscription(BatteryState, itf.uav_topic(u.id, "battery"),
                                     lambda msg, uav_id=u.id: self.view.on_battery(uav_id, msg.percentage),
                                     itf.STREAM)
        self._campaign = None
        self.diagnostics = Diagnostics(self)
        self._dropped, self._dropped_at = 0, -DROP_WARN_S
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(self.get_parameter("frame_rate_hz").value), self.push, clock=steady)
        self._campaign_timer = self.create_timer(2.0, self.find_campaign, clock=steady)

    def on_log(self, msg: Log) -> None:
        if msg.name != self.get_logger().name:
            self.view.on_log(msg)

    def on_campaign(self, msg) -> None:
        self.view.on_campaign(flatten((n, getattr(msg, n)) for n in msg.get_fields_and_field_types()))

    def find_campaign(self) -> None:
        """Subscribe to ``/fleet/campaign`` (latched) once some node offers it, whatever its type."""
        types = dict(self.get_topic_names_and_types()).get(CAMPAIGN_TOPIC)
        if not types:
            return
        package, _, name = types[0].partition("/msg/")
        try:
            msg_type = getattr(importlib.import_module(f"{package}.msg"), name)
        except (ImportError, AttributeError):
            self.get_logger().warning(f"{CAMPAIGN_TOPIC} has type {types[0]}, which is not installed here")
        else:
            self._campaign = self.create_subscription(msg_type, CAMPAIGN_TOPIC, self.on_campaign, itf.LATCHED)
        self._campaign_timer.cancel()

    def push(self) -> None:
        """Hand what changed to the server (pages that need a whole state get a snapshot)."""
        dropped, pages = self.server.dropped_frames, self.server.clients
        self.view.set_server(dropped, pages)
        now = time.monotonic()
        if dropped > self._dropped:
            self._dropped, self._dropped_at = dropped, now
        lagging = now - self._dropped_at < DROP_WARN_S
        self.diagnostics.set(WARN if lagging else OK,
                             f"frames dropped for a slow page ({dropped} in all)" if lagging else
                             f"serving {self.url} to {pages} page(s)", url=self.url, pages=pages, dropped_frames=dropped)
        delta = self.view.delta()
        self.server.publish(_compact(delta) if delta else None, lambda: _compact(self.view.snapshot()))

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> int:
    return itf.run_node(WebViewNode, "web_view", (WebViewError, ScenarioError, ValueError, OSError), args)


if __name__ == "__main__":
    sys.exit(main())
