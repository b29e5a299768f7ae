"""planner node: plans the mission and publishes the fleet plan, per-UAV routes and RViz markers.

Runs the core pipeline (collection points, priority k-means, DE search) on the scenario named
by ``scenario_file`` (the built-in Mount Dandenong scenario when empty), serves
``/planner/replan`` and re-plans when ``/fleet/sensor_updates`` reports a sensor added or dead.
Every plan, and the sensors added or dead, are committed to its mission store before they are
published: a restarted planner republishes its latest plan and numbers the next one after it.
"""

from __future__ import annotations

import sys
from dataclasses import asdict

from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from uav_fleet_msgs.msg import FleetPlan, Route, SensorNetwork, SensorNetworkUpdate, UavStatus
from uav_fleet_msgs.srv import Replan

from ..core.vehicle import TERMINAL_STATES, VehicleState
from ..core.collection_points import CollectionPoint
from ..core.default_scenario import load_default_scenario
from ..core.pipeline import PlannerSettings, plan_mission
from ..core.plan import Plan, plan_from_json, plan_to_json
from ..core.replan import FleetState, UavState, battery_to_plan_with, replan
from ..core.search.settings import SearchSettings
from ..core.scenario import Scenario, ScenarioError, Sensor, load_scenario
from ..mission_store import StoreError
from . import interfaces as itf
from .diagnostics import OK, WARN, Diagnostics
from .sim_time import ClockWatch
from .state import open_node_store


class PlannerNode(Node):
    """Plans on start-up, publishes the plan (latched) and re-plans on request."""

    def __init__(self, **kwargs) -> None:
        super().__init__("planner", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("scenario_file", "", d(description="Scenario YAML; empty = built-in default"))
        default = SearchSettings()
        self.declare_parameter("mode", str(default.mode), d(description="collaborative | non_collaborative"))
        self.declare_parameter("algorithm", str(default.algorithm), d(description="memetic (improved) | paper (as published)"))
        self.declare_parameter("seed", default.seed, d(description="Seed of every stochastic step"))
        self.declare_parameter("time_limit_s", 10.0, d(
            description="Wall-clock cap of the first plan (s); the plan is reproducible when generations end it first"))
        self.declare_parameter("replan_time_limit_s", 0.5, d(description="Wall-clock budget of a re-plan (s)"))
        self.declare_parameter("replan_margin_s", 60.0, d(
            description="Battery (s) held back in a re-plan for the flight while it is computed and sent"))
        self.declare_parameter("population", default.population, d(description="DE population size i_max"))
        self.declare_parameter("generations", default.generations, d(description="DE generations t_max"))
        self.declare_parameter("f_m", default.f_m, d(description="DE mutation scale F_M"))
        self.declare_parameter("f_c", default.f_c, d(description="DE crossover factor F_c"))

        self.scenario = self._load_scenario()
        self.store = open_node_store(self)
        self.plans: list[Plan] = [plan_from_json(text) for _, text in self.store.plans()]  # the current one last
        self.latest_status: dict[str, UavStatus] = {}
        self.added: list[Sensor] = [Sensor(**s) for s in self.store.get("added", [])]
        self.died: set[int] = set(self.store.get("died", []))
        self.diagnostics = Diagnostics(self)
        self.clock_watch = ClockWatch(self)

        self.plan_pub = self.create_publisher(FleetPlan, itf.FLEET_PLAN, itf.LATCHED)
        self.network_pub = self.create_publisher(SensorNetwork, itf.FLEET_NETWORK, itf.LATCHED)
        self.markers_pub = self.create_publisher(MarkerArray, itf.FLEET_MARKERS, itf.LATCHED)
        self.route_pubs = {u.id: self.create_publisher(Route, itf.uav_topic(u.id, "route"), itf.LATCHED)
                           for u in self.scenario.uavs}
        self.path_pubs = {u.id: self.create_publisher(Path, itf.uav_topic(u.id, "path"), itf.LATCHED)
                          for u in self.scenario.uavs}
        for u in self.scenario.uavs:
            self.create_subscription(UavStatus, itf.uav_topic(u.id, "status"), self.on_status, itf.STREAM)
        self.create_subscription(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, self.on_sensor_update, 10)
        self.create_service(Replan, itf.REPLAN_SERVICE, self.on_replan)

        if self.plans:
            self.get_logger().info(f"resumed with plan {self.plans[-1].plan_id} of {len(self.plans)}")
            self.publish(self.plans.pop())
        else:
            settings = self.settings(self.get_parameter("time_limit_s").value)
            self.publish(plan_mission(self.scenario, settings, plan_id=0))

    def _load_scenario(self) -> Scenario:
        path = self.get_parameter("scenario_file").value
        scenario = load_scenario(path) if path else load_default_scenario()
        self.get_logger().info(
            f"scenario {scenario.name!r} ({path or 'built-in default'}): {len(scenario.sensors)} sensors, "
            f"{len(scenario.uavs)} UAVs")
        return scenario

    def settings(self, time_limit: float) -> PlannerSettings:
        """The planner settings from the parameters, with the given time budget."""
        p = self.get_parameter
        return PlannerSettings(SearchSettings(
            algorithm=p("algorithm").value, mode=p("mode").value, seed=int(p("seed").value),
            population=int(p("population").value), generations=int(p("generations").value),
            f_m=float(p("f_m").value), f_c=float(p("f_c").value), time_limit=float(time_limit)))

    def publish(self, plan: Plan) -> FleetPlan:
        """Commit ``plan`` to the store, then publish it on every plan topic; returns the FleetPlan message."""
        self.store.save_plan(plan.plan_id, plan_to_json(plan, indent=None))
        self.plans.append(plan)
        stamp = self.get_clock().now().to_msg()
        routes = itf.route_msgs(self.scenario, plan, stamp)
        msg = itf.fleet_plan_msg(self.scenario, plan, stamp)
        self.plan_pub.publish(msg)
        for uav_id, route in routes.items():
            self.route_pubs[uav_id].publish(route)
            self.path_pubs[uav_id].publish(itf.path_msg(route))
        self.network_pub.publish(itf.network_msg(self.scenario, plan_collection_points([*self.scenario.sensors, *self.added], plan), stamp))
        self.markers_pub.publish(itf.markers_msg(self.scenario, plan, routes, stamp))
        m = plan.metrics
        self.get_logger().info(
            f"plan {plan.plan_id} ({plan.mode}, {plan.algorithm}): {len(plan.visited_sensors)} sensors on routes, "
            f"{len(plan.abandoned)} abandoned, collected priority {m.get('collected_priority', 0):.0f}")
        self.diagnostics.set(OK, f"plan {plan.plan_id} published", plan_id=plan.plan_id)
        return msg

    def on_status(self, msg: UavStatus) -> None:
        problem = itf.check_status(msg)
        if problem or msg.uav_id not in self.route_pubs:
            self.get_logger().warning(f"ignoring status: {problem or f'unknown UAV id {msg.uav_id!r}'}")
            return
        self.latest_status[msg.uav_id] = msg

    def on_sensor_update(self, msg: SensorNetworkUpdate) -> None:
        s = msg.sensor
        known = {x.id for x in self.scenario.sensors} | {x.id for x in self.added}
        if msg.event == SensorNetworkUpdate.DIED:
            if s.id not in known:
                self.get_logger().warning(f"ignoring sensor update: unknown sensor id {s.id}")
                return
            self.died.add(int(s.id))
        elif msg.event == SensorNetworkUpdate.ADDED:
            if s.id in known:
                self.get_logger().warning(f"ignoring sensor update: sensor id {s.id} already exists")
                return
            self.added.append(Sensor(id=int(s.id), x=s.position.x, y=s.position.y,
                                     data_priority=float(s.data_priority) or 50.0,
                                     buffer_fill=float(s.buffer_fill), residual_energy=float(s.residual_energy) or 1.0,
                                     priority=float(s.priority) if s.priority > 0 else None))
        else:
            self.get_logger().warning(f"ignoring sensor update with unknown event {msg.event}")
            return
        with self.store.transaction():
            self.store.put("added", [asdict(x) for x in self.added])
            self.store.put("died", sorted(self.died))
        try:
            self.publish(self.replan(dropped=set(), collected=set(), statuses={}))
        except (ScenarioError, ValueError) as e:
            self.get_logger().error(f"re-plan after sensor update failed: {e}")
            self.diagnostics.set(WARN, f"re-plan after sensor update failed: {e}")

    def on_replan(self, request: Replan.Request, response: Replan.Response) -> Replan.Response:
        statuses = {}
        for s in request.uav_states:
            problem = itf.check_status(s)
            if problem or s.uav_id not in self.route_pubs:
                response.success = False
                response.message = problem or f"unknown UAV id {s.uav_id!r}"
                return response
            statuses[s.uav_id] = s
        unknown = [u for u in request.dropped_uav_ids if u not in self.route_pubs]
        if unknown:
            response.success = False
            response.message = f"unknown UAV id(s) {unknown}"
            return response
        try:
            plan = self.replan(set(request.dropped_uav_ids), set(request.collected_sensor_ids), statuses)
        except (ScenarioError, ValueError) as e:
            response.success, response.message = False, f"re-plan failed: {e}"
            self.diagnostics.set(WARN, response.message)
            return response
        self.get_logger().info(f"re-plan requested ({request.reason or 'no reason given'})")
        response.plan = self.publish(plan)
        response.success = True
        response.message = f"plan {plan.plan_id}: {len(plan.abandoned)} sensors abandoned"
        return response

    def replan(self, dropped: set[str], collected: set[int], statuses: dict[str, UavStatus]) -> Plan:
        """A new plan from the latest known state of every UAV."""
        known = {**self.latest_status, **statuses}
        now = self.get_clock().now().nanoseconds * 1e-9
        margin = float(self.get_parameter("replan_margin_s").value)
        uavs = []
        for u in self.scenario.uavs:
            s = known.get(u.id)
            terminal = s is not None and VehicleState(s.state) in TERMINAL_STATES
            alive = u.id not in dropped and not terminal
            if s is None:  # never heard of: still on the ground at its start
                uavs.append(UavState(u.id, u.start_x, u.start_y, u.endurance_s, alive=alive, airborne=False))
            else:
                collected |= set(s.sensors_collected)
                airborne = VehicleState(s.state) not in (VehicleState.IDLE, VehicleState.LANDED)
                age = now - (s.header.stamp.sec + s.header.stamp.nanosec * 1e-9)
                uavs.append(UavState(u.id, s.pose.position.x, s.pose.position.y,
                                     battery_to_plan_with(s.battery_s, age, margin, airborne),
                                     alive=alive, airborne=airborne))
        state = FleetState(uavs=uavs, collected=sorted(collected), added=list(self.added),
                           died=sorted(self.died), time_s=now)
        settings = self.settings(self.get_parameter("replan_time_limit_s").value)
        return replan(self.scenario, self.plans[-1], state, settings)


def plan_collection_points(sensors: list[Sensor], plan: Plan) -> list[CollectionPoint]:
    """The collection points a plan's stops hover at (for the network message)."""
    rho = {s.id: s.rho for s in sensors}
    hover = {s.cp_id: s for u in plan.uavs for s in u.stops}
    return [CollectionPoint(id=cp_id, x=s.x, y=s.y, sensor_ids=tuple(s.sensor_ids),
                            hover_s=s.departure_s - s.arrival_s, priority=sum(rho.get(i, 0.0) for i in s.sensor_ids))
            for cp_id, s in sorted(hover.items())]


def main(args=None) -> int:
    return itf.run_node(PlannerNode, "planner", (ScenarioError, StoreError, ValueError, OSError), args)


if __name__ == "__main__":
    sys.exit(main())
