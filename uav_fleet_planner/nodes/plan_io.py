"""What the planner and the coordinator's fallback re-plan share: the fleet state from UAV
statuses, a plan read back from its FleetPlan message, and the plan's publishers.

A plan goes out the same way whoever made it: ``fleet/plan``, every ``<uav_id>/route`` and
``<uav_id>/path``, ``fleet/network`` and ``fleet/markers``, all latched (:data:`.interfaces.LATCHED`).
The per-UAV topics' publishers and subscriptions of both nodes take no QoS event callbacks
(:data:`PER_UAV_PUB_EVENTS`, :data:`PER_UAV_SUB_EVENTS`).
This module imports the planning core (sklearn, numba), which :mod:`.interfaces` keeps out of
the UAV proxies.
"""

from __future__ import annotations

import gc
import time
from typing import Iterable, Mapping

from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from uav_fleet_msgs.msg import FleetPlan, Route, SensorNetwork, UavStatus

from ..core.collection_points import CollectionPoint
from ..core.plan import Plan, Stop, start_time_of, uav_plan_from_route
from ..core.mission.outdated import RouteStatus
from ..core.replan import FleetState, UavState, battery_to_plan_with
from ..core.scenario import Scenario, Sensor
from ..core.vehicle import TERMINAL_STATES, VehicleState
from . import interfaces as itf
from .interfaces import stamp_s


#: The QoS event callbacks of a per-UAV topic's publisher and subscription: none. rclpy's default
#: (a warning on an incompatible QoS) is one more waitable per entity, and the executor walks every
#: waitable on each wake-up: at 50 UAVs the 400 of them cost 7 ms a wake-up against 0.8 ms without,
#: more than the statuses it wakes for. Both ends of these topics take their QoS from :mod:`.interfaces`.
PER_UAV_PUB_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
PER_UAV_SUB_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)


def freeze_held() -> None:
    """Leave everything alive now (the scenario, the loaded kernels, the plans kept) out of every
    later cyclic garbage collection (:func:`gc.freeze`; reference counting still frees it): a
    full collection walked 220,000 objects at 5,000 sensors in 0.2-0.3 s, a pause that could land
    in the middle of a re-plan. Called once a node is up and after each plan it keeps; undone by
    :func:`release_held` when the node is destroyed."""
    gc.freeze()


def release_held() -> None:
    """Let the cyclic garbage collector see again what :func:`freeze_held` left out (a node
    destroyed in a process that goes on)."""
    gc.unfreeze()


def terminal(statuses: Mapping[str, UavStatus]) -> set[str]:
    """UAVs whose status says FAILED, LOST or LANDED."""
    return {u for u, s in statuses.items() if VehicleState(s.state) in TERMINAL_STATES}


def route_status(msg: UavStatus) -> RouteStatus:
    """The :class:`.core.mission.outdated.RouteStatus` of a status message."""
    p = msg.pose.position
    return RouteStatus(VehicleState(msg.state), int(msg.plan_id), int(msg.current_waypoint), p.x, p.y, msg.battery_s,
                       tuple(int(i) for i in msg.sensors_collected), tuple(int(i) for i in msg.sensors_missed))


def fleet_state(scenario: Scenario, statuses: Mapping[str, UavStatus], out: set[str], collected: Iterable[int],
                added: list[Sensor], died: Iterable[int], now_s: float, margin_s: float) -> FleetState:
    """The :class:`.core.replan.FleetState` of a re-plan at mission time ``now_s``: each UAV where
    its newest status puts it (a UAV never heard of is on the ground at its start), with the battery
    it may spend (:func:`.core.replan.battery_to_plan_with`); those ``out`` or terminal are dead;
    what any status says collected counts as collected."""
    out = out | terminal(statuses)
    collected = set(collected)
    uavs = []
    for u in scenario.uavs:
        s = statuses.get(u.id)
        if s is None:
            uavs.append(UavState(u.id, u.start_x, u.start_y, u.endurance_s, alive=u.id not in out, airborne=False))
            continue
        collected |= set(s.sensors_collected)
        airborne = VehicleState(s.state) not in (VehicleState.IDLE, VehicleState.LANDED)
        uavs.append(UavState(u.id, s.pose.position.x, s.pose.position.y,
                             battery_to_plan_with(s.battery_s, now_s - stamp_s(s), margin_s, airborne),
                             alive=u.id not in out, airborne=airborne))
    return FleetState(uavs=uavs, collected=sorted(collected), added=list(added), died=sorted(died), time_s=now_s)


def assignments(msg: FleetPlan) -> dict[str, list[int]]:
    """UAV id -> the sensors its route reads, in order, for every route of ``msg``."""
    return {r.uav_id: [int(s) for w in r.waypoints for s in w.sensor_ids] for r in msg.routes}


def route_legs(msg: FleetPlan) -> dict[str, list[tuple[float, float, float]]]:
    """UAV id -> (x, y, hover_s) of each waypoint of its route, for every route of ``msg``."""
    return {r.uav_id: [(w.position.x, w.position.y, w.departure_s - w.arrival_s) for w in r.waypoints]
            for r in msg.routes}


def abandoned_of(msg: FleetPlan) -> dict[int, str]:
    """Sensor id -> why the plan abandons it; raises ValueError when ids and reasons differ in length."""
    if len(msg.abandoned_sensor_ids) != len(msg.abandoned_reasons):
        raise ValueError("abandoned ids and reasons differ in length")
    return dict(zip(msg.abandoned_sensor_ids, msg.abandoned_reasons))


def plan_from_msg(msg: FleetPlan, scenario: Scenario) -> Plan:
    """The :class:`.core.plan.Plan` a FleetPlan message carries (to re-plan from a plan another
    node made): routes, dead UAVs, abandoned and collected sensors exactly; each UAV's take-off
    time and budget by :func:`.core.plan.uav_plan_from_route`; no search history. Raises
    ValueError naming a UAV the scenario does not have."""
    dead = set(msg.dead_uav_ids)
    rows = {m.uav_id: m for m in msg.metrics}
    uavs = []
    for r in msg.routes:
        try:
            uav = scenario.uav(r.uav_id)
        except KeyError:
            raise ValueError(f"plan {msg.plan_id}: routes: unknown UAV id {r.uav_id!r}") from None
        stops = [Stop(int(w.cp_id), [int(i) for i in w.sensor_ids], w.position.x, w.position.y, w.latitude,
                      w.longitude, w.arrival_s, w.departure_s) for w in r.waypoints]
        row = rows.get(r.uav_id)
        uavs.append(uav_plan_from_route(uav, stops, (r.start.x, r.start.y), (r.dock.x, r.dock.y),
                                        r.planned_duration_s, r.planned_distance_m,
                                        row.time_difference_s if row is not None else None,
                                        alive=r.uav_id not in dead))
    share = msg.collected_priority_share
    metrics = {"uavs": [{f: getattr(m, f) for f in ("uav_id", "operation_cost", "operation_duration_s",
                                                     "time_difference_s", "visited_sensors", "travelled_distance_m",
                                                     "time_violation_s", "collected_priority")} for m in msg.metrics],
               "collected_priority": msg.collected_priority,
               "total_priority": msg.collected_priority / share if share > 0 else 0.0}
    start_time = start_time_of(uavs)
    return Plan(plan_id=int(msg.plan_id), scenario_name=msg.scenario_name, mode=msg.mode, algorithm=msg.algorithm,
                seed=int(msg.seed), settings={}, uavs=uavs,
                abandoned={int(i): str(r) for i, r in zip(msg.abandoned_sensor_ids, msg.abandoned_reasons)},
                metrics=metrics, collected=sorted(int(i) for i in msg.collected_sensor_ids),
                start_time_s=float(start_time if start_time is not None else stamp_s(msg)))


def plan_collection_points(sensors: list[Sensor], plan: Plan) -> list[CollectionPoint]:
    """The collection points a plan's stops hover at (for the network message)."""
    rho = {s.id: s.rho for s in sensors}
    hover = {s.cp_id: s for u in plan.uavs for s in u.stops if not s.turn_point}
    return [CollectionPoint(id=cp_id, x=s.x, y=s.y, sensor_ids=tuple(s.sensor_ids),
                            hover_s=s.departure_s - s.arrival_s, priority=sum(rho.get(i, 0.0) for i in s.sensor_ids))
            for cp_id, s in sorted(hover.items())]


class PlanPublishers:
    """The latched publishers a plan goes out on, created on ``node`` for the UAVs ``uav_ids``."""

    def __init__(self, node: Node, uav_ids: Iterable[str]) -> None:
        self.plan = node.create_publisher(FleetPlan, itf.FLEET_PLAN, itf.LATCHED)
        self.network = node.create_publisher(SensorNetwork, itf.FLEET_NETWORK, itf.LATCHED)
        self.markers = node.create_publisher(MarkerArray, itf.FLEET_MARKERS, itf.LATCHED)
        self.routes = {u: node.create_publisher(Route, itf.uav_topic(u, "route"), itf.LATCHED,
                                                event_callbacks=PER_UAV_PUB_EVENTS) for u in uav_ids}
        self.paths = {u: node.create_publisher(Path, itf.uav_topic(u, "path"), itf.LATCHED,
                                               event_callbacks=PER_UAV_PUB_EVENTS) for u in uav_ids}
        self.sent = 0.0  # monotonic time the latest plan went out on fleet/plan

    def publish(self, scenario: Scenario, plan: Plan, stamp: Time, sensors: list[Sensor]) -> FleetPlan:
        """Publish ``plan`` (already committed by the caller): ``fleet/plan`` first, then each
        UAV's route and path, the network of ``sensors`` and the markers; returns the FleetPlan."""
        routes = itf.route_msgs(scenario, plan, stamp)
        msg = itf.fleet_plan_msg(scenario, plan, stamp, routes)
        self.plan.publish(msg)
        self.sent = time.monotonic()
        for uav_id, route in routes.items():
            self.routes[uav_id].publish(route)
            self.paths[uav_id].publish(itf.path_msg(route))
        self.network.publish(itf.network_msg(scenario, plan_collection_points(sensors, plan), stamp, sensors))
        self.markers.publish(itf.markers_msg(scenario, plan, routes, stamp))
        return msg
