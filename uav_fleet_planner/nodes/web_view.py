"""web_view node: the fleet live in a browser (``http://127.0.0.1:8080/`` by default).

Subscribes to ``fleet/plan``, ``fleet/network``, ``fleet/progress``, ``fleet/campaign``, every
``<uav_id>/route``, ``<uav_id>/status`` and ``<uav_id>/battery`` (names relative to the node's
namespace), ``/diagnostics`` and ``/rosout`` (WARN and worse: refusals, ignored input; both only
of the nodes in its own namespace, so two fleets on one domain keep their pages apart); keeps the
page's state in a :class:`~uav_fleet_planner.web.view.FleetView` and pushes what changed
``frame_rate_hz`` times a second to every page over a WebSocket
(:class:`~uav_fleet_planner.web.server.PushServer`, its own thread: a slow or vanished page
never slows the callbacks). The page's actions (:mod:`..web.actions`, ``POST /action``) call
the UAV's service the action names, ``<uav_id>/<service>`` (e.g. ``uav_1/uav_proxy/confirm_swap``);
beyond loopback (or with ``require_token``) each needs the token logged once at start-up; every
action, refused or not, is logged with its mission time, wall clock and origin, and is an event
on the page; the calls under way, their deadlines (``action_timeout_s``) and the answers' wording
are :class:`~uav_fleet_planner.web.actions.CallsUnderway`'s. Spun by rclpy's EventsExecutor where
there is one: at 4 UAVs the status and battery streams cost a few percent of a core less than on
the SingleThreadedExecutor.

Beyond translating and scheduling the node keeps to its own fleet (``/diagnostics`` and ``/rosout``
are shared by every namespace on the domain), hands the page's actions from the server's thread
to the executor's through a queue (its clients and its view are used from that thread only), and
reports its own health: frames dropped for a slow page within ``DROP_WARN_S`` make it a WARN.
"""

from __future__ import annotations

import json
import queue
import sys
import time
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import BatteryState
from std_srvs.srv import Trigger

from uav_fleet_msgs.msg import CampaignStatus, FleetPlan, MissionProgress, Route, SensorNetwork, UavStatus

from ..core.default_scenario import load_default_scenario
from ..core.scenario import load_scenario
from ..web.actions import (
    LOOPBACK, ActionDesk, ActionRequest, Answer, CallsUnderway, TokenGate, action_text, log_line)
from ..web.server import PushServer
from ..web.view import FleetView, flatten
from . import interfaces as itf
from .diagnostics import DIAGNOSTICS, OK, WARN, Diagnostics
from .parameters import Param, declare

#: Frames dropped within this many wall seconds make the node's diagnostic a WARN.
DROP_WARN_S = 10.0


def _compact(frame: dict) -> str:
    return json.dumps(frame, separators=(",", ":"))


class WebViewNode(Node):
    """Serves the operator page and feeds it the fleet's topics."""

    PARAMETERS = (
        Param("host", "127.0.0.1", "Address the page is served on; anything but loopback exposes it to the network "
              "(and its actions then need the start-up token)"),
        Param("port", 8080, "TCP port of the page; 0 = any free port", 0, 65535),
        Param("scenario_file", "", "Scenario YAML (map bounds, UAV ids); empty = the built-in default"),
        Param("frame_rate_hz", 5.0, "Wall-clock rate at which changes are pushed to the pages", 0.5, 50.0),
        Param("client_queue", 16, "Frames queued per page before frames for it are dropped (it then gets a "
              "snapshot)", 1, 1000),
        Param("require_token", False, "The page's actions need the start-up token on loopback too (beyond "
              "loopback they always do)"),
        Param("action_timeout_s", 5.0, "Longest wait (wall s) for a UAV's service to answer a page's action",
              0.5, 60.0),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__("web_view", **kwargs)
        declare(self, self.PARAMETERS)
        path = self.get_parameter("scenario_file").value
        scenario = load_scenario(path) if path else load_default_scenario()
        host = self.get_parameter("host").value
        if host not in LOOPBACK:
            self.get_logger().warning(f"host {host!r} is not loopback: the page is reachable from other machines")
        gate = TokenGate(host not in LOOPBACK or bool(self.get_parameter("require_token").value))
        self.desk = ActionDesk([u.id for u in scenario.uavs], gate)
        self.view = FleetView(scenario, self.desk.actions.values(), token_required=gate.token is not None,
                              wall_stamps=not self.get_parameter("use_sim_time").value)
        self.calls = CallsUnderway(float(self.get_parameter("action_timeout_s").value))
        self._action_clients = {(u.id, a.name): self.create_client(Trigger, itf.uav_topic(u.id, a.service))
                                for u in scenario.uavs for a in self.desk.actions.values()}
        self._asked: queue.SimpleQueue[tuple[ActionRequest, Answer | None, Callable[[Answer], None] | None]] = \
            queue.SimpleQueue()
        self.server = PushServer(host, int(self.get_parameter("port").value),
                                 int(self.get_parameter("client_queue").value), warn=self.get_logger().warning,
                                 info=self.get_logger().info, desk=self.desk, on_action=self._on_action)
        self.server.start()
        self.url = self.server.url
        with_token = f" (actions need its token: {self.url}?token={gate.token})" if gate.token else ""
        self.get_logger().info(f"operator page at {self.url}{with_token}")

        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.view.on_plan, itf.LATCHED)
        self.create_subscription(SensorNetwork, itf.FLEET_NETWORK, self.view.on_network, itf.LATCHED)
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.view.on_progress, itf.LATCHED)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self.on_diagnostics, itf.STREAM)
        self.create_subscription(Log, "/rosout", self.on_log, itf.STREAM)
        for u in scenario.uavs:
            self.create_subscription(Route, itf.uav_topic(u.id, "route"), self.view.on_route, itf.LATCHED)
            self.create_subscription(UavStatus, itf.uav_topic(u.id, "status"), self.view.on_status, itf.STREAM)
            self.create_subscription(BatteryState, itf.uav_topic(u.id, "battery"),
                                     lambda msg, uav_id=u.id: self.view.on_battery(uav_id, msg.percentage),
                                     itf.STREAM)
        self.create_subscription(CampaignStatus, itf.FLEET_CAMPAIGN, self.on_campaign, itf.LATCHED)
        self.diagnostics = Diagnostics(self)
        self._dropped, self._dropped_at = 0, -DROP_WARN_S
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(self.get_parameter("frame_rate_hz").value), self.push, clock=steady)

    def _in_fleet(self, name: str) -> bool:
        """Whether the node named ``name`` (``/a/b`` or a logger's ``a.b``) is in this node's namespace."""
        ns = self.get_namespace().strip("/")
        return not ns or name.replace(".", "/").strip("/").startswith(ns + "/")

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        ours = [s for s in msg.status if self._in_fleet(s.name)]
        if ours:
            self.view.on_diagnostics(DiagnosticArray(header=msg.header, status=ours))

    def on_log(self, msg: Log) -> None:
        if msg.name != self.get_logger().name and self._in_fleet(msg.name):
            self.view.on_log(msg)

    def on_campaign(self, msg: CampaignStatus) -> None:
        self.view.on_campaign(flatten((n, getattr(msg, n)) for n in msg.get_fields_and_field_types()))

    # -- actions ------------------------------------------------------------------------------

    def _on_action(self, asked: ActionRequest, refusal: Answer | None,
                   reply: Callable[[Answer], None] | None) -> None:
        """From the server's thread: hand the action over to the executor's (taken at the next
        frame: EventsExecutor has no guard conditions to wake it sooner)."""
        self._asked.put((asked, refusal, reply))

    def _take_actions(self) -> None:
        """Log the refused actions, call the service of each one let through."""
        while True:
            try:
                asked, refusal, reply = self._asked.get_nowait()
            except queue.Empty:
                return
            if refusal is not None:  # answered by the server already
                self._record(asked, refusal)
                continue
            client = self._action_clients[(asked.uav_id, asked.action)]
            if not client.service_is_ready():
                self._finish(asked, reply, Answer(False, f"no service {client.service_name} (is {asked.uav_id}'s "
                                                         "uav_proxy running?)", 503))
                continue
            future = client.call_async(Trigger.Request())
            self.calls.start(future, asked, reply, client.service_name, time.monotonic())
            future.add_done_callback(self._answered)

    def _answered(self, future) -> None:
        """A service's answer (or the call's failure), unless the call was given up on already."""
        if future.cancelled() or future.exception() is not None:
            done = self.calls.failed(future, str(future.exception() or "cancelled"))
        else:
            done = self.calls.answered(future, bool(future.result().success), future.result().message)
        if done is not None:
            call, answer = done
            self._finish(call.asked, call.reply, answer)

    def _time_out_calls(self, now: float) -> None:
        for future, call, answer in self.calls.overdue(now):
            self._action_clients[(call.asked.uav_id, call.asked.action)].remove_pending_request(future)
            self._finish(call.asked, call.reply, answer)

    def _finish(self, asked: ActionRequest, reply: Callable[[Answer], None], answer: Answer) -> None:
        self._record(asked, answer)
        reply(answer)

    def _record(self, asked: ActionRequest, answer: Answer) -> None:
        """An action and its outcome in the node's log and the page's events."""
        line = log_line(asked, answer, self.view.mission_t)
        if answer.ok:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)
        self.view.event("action", "info" if answer.ok else "warn" if answer.status == 200 else "error",
                        action_text(asked, answer), None, asked.wall)

    # -- frames -------------------------------------------------------------------------------

    def push(self) -> None:
        """Hand what changed to the server (pages that need a whole state get a snapshot)."""
        now = time.monotonic()
        self._take_actions()
        self._time_out_calls(now)
        dropped, pages = self.server.dropped_frames, self.server.clients
        self.view.set_server(dropped, pages)
        if dropped > self._dropped:
            self._dropped, self._dropped_at = dropped, now
        lagging = now - self._dropped_at < DROP_WARN_S
        self.diagnostics.set(WARN if lagging else OK,
                             f"frames dropped for a slow page ({dropped} in all)" if lagging else
                             f"serving {self.url} to {pages} page(s)", url=self.url, pages=pages, dropped_frames=dropped,
                             actions=self.desk.accepted, actions_refused=self.desk.refused)
        delta = self.view.delta()
        self.server.publish(_compact(delta) if delta else None, lambda: _compact(self.view.snapshot()))

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> int:
    from .lifecycle import events_executor, run_node

    return run_node(WebViewNode, "web_view", args=args, make_executor=events_executor)


if __name__ == "__main__":
    sys.exit(main())
