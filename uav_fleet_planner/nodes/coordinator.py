"""coordinator node: tracks every sensor, detects UAV drop-outs and has the planner re-plan.

Listens to ``/fleet/plan`` and every ``/<uav_id>/status``; keeps the sensor ledger (pending,
assigned, collected, abandoned with a reason) and publishes it on ``/fleet/progress``. A UAV
whose status goes silent, that reports FAILED or LOST, or whose battery falls below what the
rest of its route needs, is dropped: its sensors are released and ``/planner/replan`` is called
for the survivors. When every UAV has landed or dropped out the mission is finalised: each
sensor ends collected or abandoned with a reason. State is rebuilt after a restart from the
latched plan and the (cumulative) status stream.
"""

from __future__ import annotations

import sys
import time
from functools import partial

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from uav_fleet_msgs.msg import FleetPlan, MissionProgress, SensorNetwork, SensorState as SensorStateMsg, UavStatus
from uav_fleet_msgs.srv import Replan

from ..core.vehicle import TERMINAL_STATES, VehicleState
from ..core.default_scenario import load_default_scenario
from ..core.dropout import DropoutDetector, remaining_route_need
from ..core.ledger import SensorLedger, SensorState
from ..core.scenario import Uav, load_scenario
from . import interfaces as itf
from .parameters import Param, declare

#: States in which the rest of the route still has to be flown (battery check applies).
FLYING_ROUTE = (VehicleState.TAKING_OFF, VehicleState.EN_ROUTE, VehicleState.COLLECTING)


class CoordinatorNode(Node):
    """The fleet's sensor ledger and drop-out watchdog."""

    PARAMETERS = (
        Param("scenario_file", "", "Scenario YAML; empty = the built-in default"),
        Param("status_timeout_s", 3.0, "Wall seconds of status silence that drop a UAV", 0.1, 3600.0,
              read_only=False),
        Param("battery_margin_s", 30.0, "Battery below the rest of the route's need by more than this drops a UAV",
              0.0, 3600.0, read_only=False),
        Param("check_rate_hz", 5.0, "Wall-clock rate of drop-out checks and progress", 0.1, 1000.0),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__("coordinator", **kwargs)
        declare(self, self.PARAMETERS)
        self.add_post_set_parameters_callback(self._apply_parameters)
        path = self.get_parameter("scenario_file").value
        self.scenario = load_scenario(path) if path else load_default_scenario()
        self.uavs = {u.id: u for u in self.scenario.uavs}
        self.ledger = SensorLedger.from_sensor_ids(s.id for s in self.scenario.sensors)
        self.detector = DropoutDetector(float(self.get_parameter("status_timeout_s").value))
        self.margin_s = float(self.get_parameter("battery_margin_s").value)
        self.routes: dict[str, list] = {}
        self.latest: dict[str, UavStatus] = {}
        self.dropped: dict[str, str] = {}
        self.finished = False
        self._replan_future = None
        self._replan_wanted = False
        self._replan_started = 0.0

        self.progress_pub = self.create_publisher(MissionProgress, itf.FLEET_PROGRESS, itf.LATCHED)
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.on_plan, itf.LATCHED)
        self.create_subscription(SensorNetwork, itf.FLEET_NETWORK, self.on_network, itf.LATCHED)
        for uav in self.uavs.values():
            self.create_subscription(UavStatus, itf.uav_topic(uav.id, "status"), partial(self.on_status, uav=uav),
                                     itf.STREAM)
        self.replan_client = self.create_client(Replan, itf.REPLAN_SERVICE)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(self.get_parameter("check_rate_hz").value), self.check, clock=steady)

    def _apply_parameters(self, changed: list) -> None:
        """Apply a runtime change of the timeout or the margin (both checked by their ranges)."""
        for p in changed:
            if p.name == "status_timeout_s":
                self.detector.status_timeout_s = float(p.value)
            elif p.name == "battery_margin_s":
                self.margin_s = float(p.value)

    # -- inputs ---------------------------------------------------------------------------

    def on_network(self, msg: SensorNetwork) -> None:
        for s in msg.sensors:
            if self.ledger.add_sensor(s.id):
                self.get_logger().info(f"sensor {s.id} joined the network")

    def on_plan(self, msg: FleetPlan) -> None:
        if msg.plan_id <= self.ledger.plan_id:
            return
        if len(msg.abandoned_sensor_ids) != len(msg.abandoned_reasons):
            self.get_logger().error(f"ignoring plan {msg.plan_id}: abandoned ids and reasons differ in length")
            return
        assignments = {r.uav_id: [s for w in r.waypoints for s in w.sensor_ids] for r in msg.routes}
        abandoned = dict(zip(msg.abandoned_sensor_ids, msg.abandoned_reasons))
        for sid in [*abandoned, *(s for ids in assignments.values() for s in ids)]:
            self.ledger.add_sensor(sid)
        try:
            self.ledger.apply_plan(msg.plan_id, assignments, abandoned)
        except ValueError as e:
            self.get_logger().error(f"ignoring plan {msg.plan_id}: {e}")
            return
        self.routes = {r.uav_id: list(r.waypoints) for r in msg.routes}
        self.get_logger().info(f"plan {msg.plan_id}: {self.ledger.counts()}")
        self.publish_progress()

    def on_status(self, msg: UavStatus, uav: Uav) -> None:
        problem = itf.check_status(msg, uav)
        if problem:
            self.get_logger().warning(f"ignoring status: {problem}", throttle_duration_sec=1.0)
            return
        self.latest[msg.uav_id] = msg
        now = self.get_clock().now().nanoseconds * 1e-9
        try:
            self.ledger.mark_collected(msg.uav_id, msg.sensors_collected, now)
            for sid, reason in zip(msg.sensors_missed, msg.missed_reasons):
                self.ledger.mark_missed(msg.uav_id, sid, reason, plan_id=msg.plan_id)
        except ValueError as e:
            self.get_logger().warning(f"status of {msg.uav_id}: {e}")
        state = VehicleState(msg.state)
        # the battery check needs the route the status refers to: the latest plan's
        checkable = state in FLYING_ROUTE and msg.plan_id == self.ledger.plan_id
        self.detector.observe(msg.uav_id, state, msg.battery_s, time.monotonic(),
                              self.route_need(msg) if checkable else None, msg.detail)

    def route_need(self, msg: UavStatus) -> float:
        """Battery the rest of the UAV's planned route needs, margin included."""
        uav = self.uavs[msg.uav_id]
        waypoints = self.routes.get(msg.uav_id, [])
        left = [(w.position.x, w.position.y, w.departure_s - w.arrival_s)
                for w in (waypoints[msg.current_waypoint:] if msg.current_waypoint >= 0 else [])]
        need = remaining_route_need(msg.pose.position.x, msg.pose.position.y, left,
                                    (self.scenario.dock_x, self.scenario.dock_y), uav.speed_mps, uav.t0_s / 2,
                                    uav.reserve_s, hovering=msg.state == UavStatus.COLLECTING)
        return need - self.margin_s

    # -- periodic -------------------------------------------------------------------------

    def check(self) -> None:
        for drop in self.detector.check(time.monotonic()):
            self.dropped[drop.uav_id] = drop.reason
            released = self.ledger.release_uav(drop.uav_id, drop.reason)
            self.get_logger().warning(f"{drop.uav_id} dropped out ({drop.reason}); {len(released)} sensors released, "
                                      f"{len(self.ledger.ids(SensorState.PENDING))} pending for re-planning")
            self._replan_wanted = True
        if self._replan_wanted and self._replan_future is None and not self.finished:
            self.request_replan()
        if not self.finished and self.mission_over():
            self.finished = True
            ended = self.ledger.finalize("mission ended")
            self.get_logger().info(f"mission finished: {self.ledger.counts()}; {len(ended)} sensors abandoned at the end")
        self.publish_progress()

    def mission_over(self) -> bool:
        """Every UAV of the fleet has landed or dropped out (and no re-plan is under way)."""
        if self._replan_wanted or self._replan_future is not None or self.ledger.plan_id < 0:
            return False
        return all(uav_id in self.dropped or (uav_id in self.latest and
                                              VehicleState(self.latest[uav_id].state) in TERMINAL_STATES)
                   for uav_id in self.uavs)

    def request_replan(self) -> None:
        if not self.replan_client.service_is_ready():
            self.get_logger().warning(f"re-plan wanted but {itf.REPLAN_SERVICE} is not available; retrying",
                                      throttle_duration_sec=2.0)
            return
        self._replan_wanted = False
        request = Replan.Request(
            dropped_uav_ids=sorted(self.dropped),
            uav_states=[s for u, s in sorted(self.latest.items()) if u not in self.dropped],
            collected_sensor_ids=self.ledger.ids(SensorState.COLLECTED),
            reason="; ".join(f"{u}: {r}" for u, r in sorted(self.dropped.items())),
        )
        self._replan_started = time.monotonic()
        self._replan_future = self.replan_client.call_async(request)
        self._replan_future.add_done_callback(self.on_replan_done)

    def on_replan_done(self, future) -> None:
        self._replan_future = None
        try:
            response = future.result()
        except Exception as e:  # the service call itself failed
            self.get_logger().error(f"re-plan call failed: {e}")
            return
        latency = time.monotonic() - self._replan_started
        if response.success:
            self.get_logger().info(f"re-planned in {latency:.3f} s: {response.message}")
            self.on_plan(response.plan)
        else:
            self.get_logger().error(f"planner refused the re-plan: {response.message}")

    def publish_progress(self) -> None:
        counts = self.ledger.counts()
        rows = [SensorStateMsg(sensor_id=r.sensor_id, state=int(r.state), uav_id=r.uav_id,
                               reason=r.reason or r.note) for r in self.ledger.as_rows()]
        self.progress_pub.publish(MissionProgress(
            header=itf.header(self.get_clock().now().to_msg()), plan_id=max(self.ledger.plan_id, 0),
            total=len(rows), pending=counts["pending"], assigned=counts["assigned"], collected=counts["collected"],
            abandoned=counts["abandoned"], active_uavs=[u for u in self.uavs if u not in self.dropped],
            dropped_uavs=sorted(self.dropped), sensors=rows, finished=self.finished))


def main(args=None) -> int:
    return itf.run_node(CoordinatorNode, "coordinator", args=args)


if __name__ == "__main__":
    sys.exit(main())
