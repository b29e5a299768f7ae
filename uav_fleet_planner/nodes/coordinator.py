"""coordinator node: tracks every sensor, detects UAV drop-outs and has the planner re-plan.

Listens to ``/fleet/plan``, ``/fleet/network``, every ``/<uav_id>/status`` and
``/<uav_id>/sensor_data`` and the planner's ``/diagnostics``; publishes the ledger on
``/fleet/progress`` and calls ``/planner/replan``. The mission's rules (the ledger, drop-outs,
short batteries, failed reads, reads by another UAV, the sortie rollover, when to re-plan locally,
when the mission is finished) are the :class:`.core.mission.monitor.MissionMonitor`'s: this node
turns messages into its events, and its actions into store commits, publications, service calls
and log lines, and runs its check at ``check_rate_hz``; its other parameters are the monitor's
:class:`~.core.mission.monitor.MonitorSettings` (defaults, ranges and meaning declared there,
changes at run time passed on). Every change is committed to the mission
store before anything is published: a restarted coordinator carries on. With ``key_file`` set,
unsigned statuses and sensor data are refused and its re-plan requests are signed (:mod:`.auth`).

Beyond translating and scheduling the node keeps the latest status *messages*: a re-plan
request carries them as they came (of the UAVs the monitor names), and the local re-plan in a
silent planner's place (:func:`.core.mission.fallback.local_replan`, from what the monitor's
:class:`~.core.mission.monitor.FallbackReplan` gives) starts from the fleet state they give
(:func:`.plan_io.fleet_state`); its plan is published as the planner's (:class:`.plan_io.PlanPublishers`).
The monitor is restored from the store, its changes committed and its notes logged by
:mod:`.monitor_io`; messages are built and read by :mod:`.interfaces` and :mod:`.plan_io`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import fields
from functools import partial

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from uav_fleet_msgs.msg import FleetPlan, MissionProgress, SensorData, SensorNetwork, UavStatus
from uav_fleet_msgs.srv import Replan

from ..core.default_scenario import load_default_scenario
from ..core.mission import monitor as mon
from ..core.mission.fallback import KERNELS, local_replan
from ..core.plan import Plan
from ..core.scenario import Uav, load_scenario
from ..mission_store import StoreError
from . import interfaces as itf
from .auth import PARAMETERS as AUTH_PARAMETERS, MessageAuth
from .diagnostics import DIAGNOSTICS, Diagnostics
from .monitor_io import NoteLog, commit, open_monitor
from .parameters import Param, declare
from .plan_io import (PER_UAV_SUB_EVENTS, PlanPublishers, abandoned_of, assignments, fleet_state, freeze_held,
                      plan_from_msg, release_held, route_legs)
from .sim_time import ClockWatch
from .state import STATE_PARAMETERS, close_node_store, open_node_store

#: The parameters that are the monitor's settings (of the same names).
_SETTINGS = tuple(f.name for f in fields(mon.MonitorSettings))


class CoordinatorNode(Node):
    """The fleet's sensor ledger and drop-out watchdog: messages to and from a MissionMonitor."""

    STATE_PARAMETERS = STATE_PARAMETERS  # declared by open_node_store (--help lists them)
    PARAMETERS = (
        Param("scenario_file", "", "Scenario YAML; empty = the built-in default"),
        Param("check_rate_hz", 5.0, "Wall-clock rate of drop-out checks and progress", 0.1, 1000.0),
        *(Param(f.name, f.default, f.metadata["description"], f.metadata["low"], f.metadata["high"],
                read_only=not f.metadata["live"]) for f in fields(mon.MonitorSettings)),
    ) + AUTH_PARAMETERS

    # the monitor's state, as the node's
    ledger = property(lambda self: self.monitor.ledger)
    dropped = property(lambda self: self.monitor.dropped)
    finished = property(lambda self: self.monitor.finished)
    route_sensors = property(lambda self: self.monitor.route_sensors)
    short_of_battery = property(lambda self: self.monitor.short_of_battery)
    fallback_plan_id = property(lambda self: self.monitor.fallback_plan_id)
    links = property(lambda self: self.monitor.links)
    _planner_silent = property(lambda self: self.monitor.planner_silent)

    def __init__(self, **kwargs) -> None:
        super().__init__("coordinator", **kwargs)
        values = declare(self, self.PARAMETERS)
        path = values["scenario_file"]
        self.scenario = load_scenario(path) if path else load_default_scenario()
        self.uavs = {u.id: u for u in self.scenario.uavs}
        self.store = open_node_store(self)
        self.monitor = open_monitor(self.scenario, mon.MonitorSettings(**{k: values[k] for k in _SETTINGS}),
                                    self.store, time.monotonic())
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.latest: dict[str, UavStatus] = {}
        self.notes = NoteLog(self.get_logger())
        self._replan_future = None
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._planner_name = f"{self.get_namespace().rstrip('/')}/planner"
        self._commit([])
        if self.store.resumed:
            self.get_logger().info(f"resumed: plan {self.ledger.plan_id}, {self.ledger.counts()}, "
                                   f"dropped {sorted(self.dropped) or 'none'}")
        self.diagnostics = Diagnostics(self)
        self.auth = MessageAuth(self, self.diagnostics)
        self.clock_watch = ClockWatch(self)
        self.progress_pub = self.create_publisher(MissionProgress, itf.FLEET_PROGRESS, itf.LATCHED)
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.on_plan, itf.PLANS_IN)
        self.create_subscription(SensorNetwork, itf.FLEET_NETWORK, self.on_network, itf.LATCHED)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self.on_diagnostics, 10)
        for uav_id, uav in self.uavs.items():
            self.create_subscription(UavStatus, itf.uav_topic(uav_id, "status"), partial(self.on_status, uav=uav),
                                     itf.STREAM, event_callbacks=PER_UAV_SUB_EVENTS)
            self.create_subscription(SensorData, itf.uav_topic(uav_id, "sensor_data"),
                                     lambda msg, u=uav_id: self.on_sensor_data(u, msg), itf.STREAM,
                                     event_callbacks=PER_UAV_SUB_EVENTS)
        self.replan_client = self.create_client(Replan, itf.REPLAN_SERVICE)
        self.plan_out = PlanPublishers(self, self.uavs)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(values["check_rate_hz"]), self.check, clock=steady)
        freeze_held()

    def _apply_parameters(self, changed: list) -> None:
        """Apply a runtime change of a timeout, a margin or the fallback (ranges checked on set)."""
        self.monitor.configure(**{p.name: p.value for p in changed if p.name in _SETTINGS})

    # -- actions --------------------------------------------------------------------------

    def _commit(self, actions: list[mon.Action]) -> None:
        """Commit what ``actions`` change (:func:`.monitor_io.commit`), then take the rest of
        them: logs, publications, calls."""
        commit(self.store, self.monitor, actions, self.now_s())
        for a in actions:
            match a:
                case mon.Note():
                    self.notes.log(a)
                case mon.PlanApplied():
                    self.publish_progress(time.monotonic())
                    freeze_held()
                case mon.CancelReplan():
                    self._cancel_request()
                case mon.RequestReplan():
                    self.request_replan(a)
                case mon.FallbackReplan():
                    self.fallback_replan(a)
                case mon.CheckNow():
                    self.check()

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ---------------------------------------------------------------------------

    def on_network(self, msg: SensorNetwork) -> None:
        """The network as the planner last published it (a sensor that cannot be read: that one ignored)."""
        added, died, problems = itf.network_changes(msg, {s.id for s in self.scenario.sensors})
        for problem in problems:
            self.get_logger().error(f"fleet/network: {problem}", throttle_duration_sec=2.0)
        self._commit(self.monitor.on_network([(s.id, s.data_bytes) for s in msg.sensors], added, died))

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        """The planner's heartbeat."""
        if any(s.name == self._planner_name for s in msg.status):
            self._commit(self.monitor.planner_heard(time.monotonic()))

    def on_plan(self, msg: FleetPlan, plan: Plan | None = None) -> None:
        """A plan (``plan``: its core Plan when made here) for the monitor."""
        if not self.monitor.is_new(msg.plan_id):
            return
        try:
            abandoned = abandoned_of(msg)
            plan = plan or plan_from_msg(msg, self.scenario)
        except ValueError as e:
            self.get_logger().error(f"ignoring plan {msg.plan_id}: {e}")
            return
        self._commit(self.monitor.on_plan(plan, assignments(msg), abandoned, route_legs(msg), time.monotonic()))

    def on_status(self, msg: UavStatus, uav: Uav) -> None:
        """A status, checked (:func:`.interfaces.checked_status`), for the monitor."""
        if self.auth.refused(itf.uav_topic(uav.id, "status"), msg):
            return
        used, verdict = itf.checked_status(msg, uav, self.latest.get(uav.id), self.monitor.known_sensors())
        if used is None:
            self._commit(self.monitor.refused(uav.id, verdict.refused, time.monotonic()))
            return
        actions = self.monitor.on_status(itf.monitor_status(used, verdict), time.monotonic())
        if any(isinstance(a, mon.KeepStatus) for a in actions):
            self.latest[uav.id] = used
        self._commit(actions)

    def on_sensor_data(self, topic_uav: str, msg: SensorData) -> None:
        """An upload report on ``topic_uav``'s topic, for the monitor."""
        if self.auth.refused(itf.uav_topic(topic_uav, "sensor_data"), msg):
            return
        self._commit(self.monitor.on_read(topic_uav, msg.sensor_id, itf.stamp_s(msg), msg.data_bytes, msg.upload_s,
                                          msg.ok, msg.uav_id))

    # -- periodic -------------------------------------------------------------------------

    def check(self) -> None:
        now = time.monotonic()
        self._commit(self.monitor.tick(now))
        self._commit(self.monitor.finish_if_over(now))
        self.report_health(now)
        self.publish_progress(now)

    def fallback_replan(self, a: mon.FallbackReplan) -> None:
        """Re-plan in the silent planner's place and publish the plan as the planner does."""
        self._cancel_request()
        waited = KERNELS.wait()
        if waited > 0.01:
            self.get_logger().info(f"fallback re-plan waited {waited:.2f} s for the search's kernels to load")
        started = time.monotonic()
        state = fleet_state(self.scenario, self.latest, set(a.out), a.collected, list(a.added), a.died, self.now_s(),
                            a.margin_s)
        try:
            plan = local_replan(self.scenario, a.previous, state, a.time_limit_s)
        except ValueError as e:
            self._commit(self.monitor.fallback_failed(str(e)))
            return
        self._commit(self.monitor.fallback_made(plan, time.monotonic() - started))
        msg = self.plan_out.publish(self.scenario, plan, self.get_clock().now().to_msg(), self.monitor.network_sensors())
        self.on_plan(msg, plan)

    def _cancel_request(self) -> None:
        if self._replan_future is not None:
            self.replan_client.remove_pending_request(self._replan_future)
            self._replan_future = None

    def request_replan(self, ask: mon.RequestReplan) -> None:
        if self.monitor.settings.fallback_replan:  # a fallback re-plan may follow: its kernels load meanwhile
            KERNELS.start()
        if not self.replan_client.service_is_ready():
            self.get_logger().warning(f"re-plan wanted but {itf.REPLAN_SERVICE} is not available; retrying",
                                      throttle_duration_sec=2.0)
            return
        request = itf.replan_request(ask, [self.latest[u] for u in ask.reporting])
        self.monitor.replan_sent(time.monotonic())
        self._replan_future = self.replan_client.call_async(self.auth.sign(request))
        self._replan_future.add_done_callback(self.on_replan_done)

    def on_replan_done(self, future) -> None:
        if future is not self._replan_future:
            return  # given up on already
        self._replan_future = None
        try:
            response = future.result()
        except Exception as e:  # the service call itself failed
            self._commit(self.monitor.replan_answered("failed", str(e), time.monotonic()))
            return
        outcome = "planned" if response.success else "refused"
        self._commit(self.monitor.replan_answered(outcome, response.message, time.monotonic()))
        if response.success:
            self.on_plan(response.plan)

    def report_health(self, now: float) -> None:
        """The node's and each UAV link's diagnostics; problems are logged when they start."""
        if self._sim_time:
            self.monitor.clock(self.get_clock().now().nanoseconds, now)
        health = self.monitor.health(now)
        if health.note:
            self.notes.log(health.note)
        self.diagnostics.report(health)

    def publish_progress(self, now: float) -> None:
        """The ledger on ``fleet/progress`` when it is due
        (:meth:`~.core.mission.monitor.MissionMonitor.progress_due`)."""
        if not self.monitor.progress_due(now):
            return
        self.monitor.progress_published(now)
        self.progress_pub.publish(itf.progress_msg(self.ledger, self.uavs, self.dropped, self.finished,
                                                   self.get_clock().now().to_msg()))

    def destroy_node(self) -> None:
        close_node_store(self)
        release_held()
        super().destroy_node()


def main(args=None) -> int:
    from .lifecycle import events_executor, run_node

    return run_node(CoordinatorNode, "coordinator", (StoreError,), args, make_executor=events_executor)


if __name__ == "__main__":
    sys.exit(main())
