"""planner node: plans the mission and publishes the fleet plan, per-UAV routes and RViz markers.

Runs the core pipeline (collection points, priority k-means, DE search) on the scenario named
by ``scenario_file`` (the built-in Mount Dandenong scenario when empty), serves
``planner/replan`` and re-plans when ``fleet/sensor_updates`` reports sensors added or dead.
The first plan is made in the constructor, so the node serves nothing until it is published;
before it every compiled search kernel is loaded (:func:`.core.search.warm_up`), so that no
time-limited plan, the first re-plan included, is charged for loading or compiling one.
Every plan, and the sensors added or dead, are committed to its mission store before they are
published: a restarted planner republishes its latest plan and numbers the next one after it.

Input is checked where it enters (:mod:`.core.inputs`): a status only from its own UAV's topic
and with a known state, a field that cannot be true left out (the rest used), a battery above
the endurance planned as the endurance; a sensor update (id free for ADDED, known and alive for
DIED, fields in range, on the map) before it is staged; a re-plan request only with known UAV
and sensor ids (its statuses checked as those on the topics). With ``key_file`` set, statuses, sensor updates and re-plan
requests without a valid authentication tag are refused first (:mod:`.auth`). Sensor updates
are batched: one re-plan when ``sensor_batch_s`` passes without another (or after
``MAX_BURST_S`` of a steady stream). A re-plan never gives work to a UAV that is out: dead in
the current plan (out stays out), dropped by the request, or FAILED, LOST or LANDED by its
newest status. A request re-plans only when the current plan is out of date (see
:func:`.core.mission.outdated.why_replan`); otherwise it is answered with the current plan, so a caller
cannot reshuffle routes mid-flight and have a sensor that one UAV is reading given to another.

With ``campaign`` true the planner flies sortie after sortie (:mod:`.campaign`): the first plan
and each next one come from the campaign's look-ahead, re-plans work on the network as it
stood at the sortie's launch.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, replace
from functools import partial

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from uav_fleet_msgs.msg import FleetPlan, SensorNetworkUpdate, UavStatus
from uav_fleet_msgs.srv import Replan

from ..core.default_scenario import load_default_scenario
from ..core.mission.outdated import why_replan
from ..core.pipeline import PlannerSettings, plan_mission
from ..core.plan import Plan, plan_from_json, plan_to_json
from ..core.replan import replan
from ..core.scenario import MAX_SENSORS, Scenario, ScenarioError, Sensor, Uav, load_scenario
from ..core.search import warm_up
from ..core.search.settings import Algorithm, Mode, SearchSettings
from ..core.vehicle import VehicleState
from ..mission_store import StoreError
from . import interfaces as itf
from .auth import PARAMETERS as AUTH_PARAMETERS, MessageAuth
from .campaign import PARAMETERS as CAMPAIGN_PARAMETERS, CampaignRunner
from .diagnostics import OK, WARN, Diagnostics
from .parameters import Param, declare
from .plan_io import (PER_UAV_SUB_EVENTS, PlanPublishers, assignments, fleet_state, freeze_held, plan_from_msg,
                      release_held, route_status, stamp_s)
from .sim_time import ClockWatch
from .state import STATE_PARAMETERS, open_node_store

#: A steady stream of sensor updates is re-planned at least this often (wall s).
MAX_BURST_S = 2.0
#: The search's defaults, which the parameters take.
_DEFAULT = SearchSettings()


class PlannerNode(Node):
    """Plans on start-up, publishes the plan (latched) and re-plans on request or sensor updates."""

    STATE_PARAMETERS = STATE_PARAMETERS  # declared by open_node_store (--help lists them)
    PARAMETERS = (
        Param("scenario_file", "", "Scenario YAML; empty = the built-in Mount Dandenong scenario"),
        Param("mode", str(_DEFAULT.mode), "How the UAVs share the network (next re-plan)",
              choices=tuple(m.value for m in Mode), read_only=False),
        Param("algorithm", str(_DEFAULT.algorithm), "memetic (the project's) or paper (as published) "
              "(next re-plan)", choices=tuple(a.value for a in Algorithm), read_only=False),
        Param("seed", _DEFAULT.seed, "Seed of every stochastic step (next re-plan)", 0, 2**63 - 1, read_only=False),
        Param("time_limit_s", 0.0, "Wall-clock cap of the first plan (s); 0 = none: the plan ends on "
              "generations, so the same seed gives the same plan under any load", 0.0, 3600.0),
        Param("replan_time_limit_s", 0.5, "Wall-clock budget of a re-plan (s)", 0.01, 600.0, read_only=False),
        Param("replan_margin_s", 60.0, "Battery (s) held back per airborne UAV in a re-plan for the flight "
              "while it is computed and sent", 0.0, 3600.0, read_only=False),
        Param("population", _DEFAULT.population, "DE population size i_max (next re-plan)", 4, 10_000,
              read_only=False),
        Param("generations", _DEFAULT.generations, "DE generations t_max (next re-plan)", 0, 1_000_000,
              read_only=False),
        Param("f_m", _DEFAULT.f_m, "DE mutation scale F_M, in (0, 2] (next re-plan)", 0.0, 2.0, read_only=False),
        Param("f_c", _DEFAULT.f_c, "DE crossover factor F_c (next re-plan)", 0.0, 1.0, read_only=False),
        Param("sensor_batch_s", 0.25, "Wall seconds without a sensor update that end a burst and re-plan it",
              0.0, 10.0, read_only=False),
    ) + CAMPAIGN_PARAMETERS + AUTH_PARAMETERS

    def __init__(self, **kwargs) -> None:
        super().__init__("planner", **kwargs)
        declare(self, self.PARAMETERS, check=_settings_problem)
        self.scenario = self._load_scenario()
        self.uavs: dict[str, Uav] = {u.id: u for u in self.scenario.uavs}
        self.store = open_node_store(self)
        self.plans: list[Plan] = [plan_from_json(text) for _, text in self.store.plans()]  # the current one last
        self.latest_status: dict[str, UavStatus] = {}
        self.added: list[Sensor] = [Sensor(**s) for s in self.store.get("added", [])]
        self.died: set[int] = set(self.store.get("died", []))
        self.diagnostics = Diagnostics(self)
        self.auth = MessageAuth(self, self.diagnostics)
        self._staged_added: dict[int, Sensor] = {}  # validated updates waiting for the batch re-plan
        self._staged_died: set[int] = set()
        self._refresh_known()  # every sensor id a status may name, refreshed on each change
        self._burst = (0.0, 0.0)  # wall times of the first and the latest staged update
        self._refused = 0
        self._capped_told: set[str] = set()  # UAVs whose battery above the endurance was reported
        self.clock_watch = ClockWatch(self)

        self.plan_out = PlanPublishers(self, self.uavs)
        for uav in self.scenario.uavs:
            self.create_subscription(UavStatus, itf.uav_topic(uav.id, "status"), partial(self.on_status, uav=uav),
                                     itf.STREAM, event_callbacks=PER_UAV_SUB_EVENTS)
        self.create_subscription(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, self.on_sensor_update,
                                 itf.SENSOR_UPDATES)
        self.create_service(Replan, itf.REPLAN_SERVICE, self.on_replan)
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.on_fleet_plan, itf.PLANS_IN)
        self.create_timer(0.05, self.flush_sensor_updates, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.campaign = CampaignRunner.attach(self, self.store, self.scenario, self.publish)

        warm_up()  # every compiled kernel loaded now, so no time-limited plan pays for it
        if self.plans:
            self.get_logger().info(f"resumed with plan {self.plans[-1].plan_id} of {len(self.plans)}")
            self.publish(self.plans.pop())
        elif self.campaign is not None:
            self.campaign.launch_when_due()
        else:
            settings = self.settings(self.get_parameter("time_limit_s").value)
            plan = plan_mission(self.scenario, settings, plan_id=0)
            limit = settings.search.generations
            if limit is not None and plan.generations_run < limit:
                self.get_logger().warning(
                    f"time_limit_s ({settings.search.time_limit:g} s) ended the first plan after "
                    f"{plan.generations_run} of {limit} generations: this plan depends on the machine's speed "
                    "and load (time_limit_s 0 = no cap)")
            self.publish(plan)

    def _load_scenario(self) -> Scenario:
        path = self.get_parameter("scenario_file").value
        scenario = load_scenario(path) if path else load_default_scenario()
        self.get_logger().info(
            f"scenario {scenario.name!r} ({path or 'built-in default'}): {len(scenario.sensors)} sensors, "
            f"{len(scenario.uavs)} UAVs")
        return scenario

    def settings(self, time_limit: float) -> PlannerSettings:
        """The planner settings from the parameters, with the given time budget."""
        return _settings({n: self.get_parameter(n).value for n in _SETTINGS}, time_limit)

    def publish(self, plan: Plan) -> FleetPlan:
        """Commit ``plan`` to the store, then publish it on every plan topic; returns the FleetPlan message."""
        self.store.save_plan(plan.plan_id, plan_to_json(plan, indent=None))
        self.plans.append(plan)
        sensors = [replace(s, alive=False) if s.id in self.died else s
                   for s in (*self.current_scenario.sensors, *self.added)]
        msg = self.plan_out.publish(self.current_scenario, plan, self.get_clock().now().to_msg(), sensors)
        m = plan.metrics
        self.get_logger().info(
            f"plan {plan.plan_id} ({plan.mode}, {plan.algorithm}): {len(plan.visited_sensors)} sensors on routes, "
            f"{len(plan.abandoned)} abandoned, collected priority {m.get('collected_priority', 0):.0f}")
        self.diagnostics.set(OK, f"plan {plan.plan_id} published", plan_id=plan.plan_id)
        freeze_held()
        return msg

    # -- inputs ---------------------------------------------------------------------------

    def on_status(self, msg: UavStatus, uav: Uav) -> None:
        if self.auth.refused(itf.uav_topic(uav.id, "status"), msg):
            return
        used, verdict = itf.checked_status(msg, uav, self.latest_status.get(uav.id), self._known_sensors())
        if used is None:
            self._refuse(f"ignoring status: {verdict.refused}")
            return
        for problem in verdict.problems:
            self._refuse(f"field left out: {problem}")
        if verdict.capped and uav.id not in self._capped_told:
            self._capped_told.add(uav.id)
            self.get_logger().warning(verdict.capped)
            self.diagnostics.set(WARN, verdict.capped, link=uav.id)
        self.latest_status[uav.id] = used

    def _refuse(self, what: str) -> None:
        """Log a refused input, throttled so that a flood writes a line a second, with the count."""
        self._refused += 1
        self.get_logger().warning(f"{what} ({self._refused} inputs refused so far)", throttle_duration_sec=1.0)

    def on_sensor_update(self, msg: SensorNetworkUpdate) -> None:
        if self.auth.refused(itf.FLEET_SENSOR_UPDATES, msg):
            return
        burst_on = self._staged
        problem = self._stage(msg)
        if problem:
            self._refuse(f"refused sensor update: {problem}")
            return
        now = time.monotonic()
        self._burst = (self._burst[0] if burst_on else now, now)

    @property
    def _staged(self) -> bool:
        return bool(self._staged_added or self._staged_died)

    def _known_sensors(self) -> set[int]:
        """The ids of the scenario's, the added and the staged sensors (kept, not rebuilt per
        status: 50 UAVs at 10 Hz over 5,000 sensors would rebuild 2.5 million a second)."""
        return self._known

    def _refresh_known(self) -> None:
        self._known: set[int] = ({s.id for s in self.scenario.sensors} | {s.id for s in self.added}
                                 | set(self._staged_added))

    def _stage(self, msg: SensorNetworkUpdate) -> str | None:
        """Validate one sensor update and stage it for the next re-plan; why not, or None."""
        sid = int(msg.sensor.id)
        known = self._known_sensors()
        if msg.event == SensorNetworkUpdate.DIED:
            dead = {s.id for s in self.scenario.sensors if not s.alive} | self.died | self._staged_died
            if sid not in known:
                return f"DIED: unknown sensor id {sid}"
            if sid in dead:
                return f"DIED: sensor {sid} is already dead"
            self._staged_died.add(sid)
            return None
        if msg.event != SensorNetworkUpdate.ADDED:
            return f"unknown event {msg.event}"
        if sid in known:
            return f"ADDED: sensor id {sid} already exists"
        if len(known) >= MAX_SENSORS:
            return f"ADDED: sensor {sid}: the network already holds the limit of {MAX_SENSORS} sensors"
        try:
            sensor = itf.sensor_from_msg(msg.sensor)
            self.scenario.check_position("sensor.position", sensor.x, sensor.y)
        except ValueError as exc:
            return f"ADDED: sensor {sid}: {exc}"
        self._staged_added[sid] = sensor
        self._known.add(sid)
        return None

    def flush_sensor_updates(self) -> None:
        """Re-plan the staged sensor updates once the burst is over (or has lasted MAX_BURST_S)."""
        if not self._staged:
            return
        first, last = self._burst
        now = time.monotonic()
        if now - last < self.get_parameter("sensor_batch_s").value and now - first < MAX_BURST_S:
            return
        count = len(self._staged_added) + len(self._staged_died)
        out = {u.uav_id for u in self.plans[-1].uavs if not u.alive}
        try:
            plan = self.replan(out, set(), {})
        except ScenarioError as e:
            self.get_logger().error(f"re-plan after {count} sensor updates failed: {e}")
            self.diagnostics.set(WARN, f"re-plan after {count} sensor updates failed: {e}")
            return
        self.get_logger().info(f"re-planned {count} sensor updates in one batch")
        self.publish(plan)

    def on_fleet_plan(self, msg: FleetPlan) -> None:
        """A plan on ``fleet/plan`` newer than this planner's latest was made by another node (the
        coordinator's fallback while this planner was down): adopt it, so the next plan numbers on
        from it. One of the same id with other routes (made while this planner was busy or before
        it heard of it) leaves the UAVs split between two plans: re-plan at once, as plan id + 1."""
        latest = self.plans[-1] if self.plans else None
        if latest is None or msg.plan_id < latest.plan_id:
            return
        if msg.plan_id == latest.plan_id and assignments(msg) == {u.uav_id: u.sensor_ids for u in latest.uavs}:
            return  # this planner's own plan
        try:
            adopted = plan_from_msg(msg, self.current_scenario)
        except ValueError as e:
            self.get_logger().error(f"ignoring fleet/plan {msg.plan_id}: {e}")
            return
        if msg.plan_id > latest.plan_id:
            self.publish(adopted)  # committed, and latched here again (the same id changes nothing downstream)
            self.get_logger().warning(f"adopted plan {adopted.plan_id} from fleet/plan (made by another node); "
                                      f"the next plan is {adopted.plan_id + 1}")
            self.diagnostics.set(WARN, f"adopted plan {adopted.plan_id} made by another node",
                                 plan_id=adopted.plan_id)
            return
        self.get_logger().warning(f"plan {msg.plan_id} on fleet/plan differs from this planner's plan "
                                  f"{latest.plan_id}: re-planning so that every UAV flies one plan")
        out = {u.uav_id for p in (latest, adopted) for u in p.uavs if not u.alive}
        try:
            self.publish(self.replan(out, set(adopted.collected), {}))
        except ScenarioError as e:
            self.get_logger().error(f"re-plan after two plans {msg.plan_id} failed: {e}")

    def on_replan(self, request: Replan.Request, response: Replan.Response) -> Replan.Response:
        started = time.monotonic()
        why = self.auth.refused(itf.REPLAN_SERVICE, request)
        if why:
            response.success, response.message = False, f"refused: authentication {why}"
            return response
        problem, statuses = self._check_request(request)
        if problem:
            response.success, response.message = False, problem
            self.get_logger().warning(f"refused re-plan request: {problem}")
            return response
        current = self.plans[-1]
        out = set(request.dropped_uav_ids) | {u.uav_id for u in current.uavs if not u.alive}
        collected = set(request.collected_sensor_ids)
        newest = self._newest(dict(self.latest_status), statuses)
        why = why_replan(current, self.uavs, out, collected, {u: route_status(m) for u, m in newest.items()},
                         bool(self._staged))
        if why is None:
            response.success, response.plan = True, itf.fleet_plan_msg(self.scenario, current,
                                                                        self.get_clock().now().to_msg())
            response.message = f"nothing changed since plan {current.plan_id}: not re-planned"
            self.get_logger().info(f"re-plan request ({request.reason or 'no reason given'}): {response.message}")
            return response
        try:
            checked = time.monotonic()
            plan = self.replan(out, collected, statuses)
        except ScenarioError as e:
            response.success, response.message = False, f"re-plan failed: {e}"
            self.get_logger().error(response.message)
            self.diagnostics.set(WARN, response.message)
            return response
        self.get_logger().info(f"re-plan requested ({request.reason or 'no reason given'}): {why}")
        planned = time.monotonic()
        response.plan = self.publish(plan)
        self.get_logger().info(f"re-plan {plan.plan_id} served in {time.monotonic() - started:.3f} s: request "
                               f"checks {checked - started:.3f} s, re-plan {planned - checked:.3f} s, store and "
                               f"fleet/plan {self.plan_out.sent - planned:.3f} s, routes, network, "
                               f"markers {time.monotonic() - self.plan_out.sent:.3f} s; the plan's note: {plan.note}")
        response.success = True
        response.message = f"plan {plan.plan_id}: {len(plan.abandoned)} sensors abandoned"
        return response

    def _check_request(self, request: Replan.Request) -> tuple[str | None, dict[str, UavStatus]]:
        """Why a re-plan request cannot be served (or None), and its usable statuses by UAV."""
        statuses = {}
        for s in request.uav_states:
            if s.uav_id not in self.uavs:
                return f"uav_states: unknown UAV id {s.uav_id!r}", {}
            used, verdict = itf.checked_status(s, self.uavs[s.uav_id], self.latest_status.get(s.uav_id),
                                               self._known_sensors())
            for problem in [verdict.refused] if used is None else verdict.problems:
                self._refuse(f"re-plan request: uav_states: {problem}")
            if used is not None:
                statuses[s.uav_id] = used
        unknown = sorted(set(request.dropped_uav_ids) - set(self.uavs))
        if unknown:
            return f"dropped_uav_ids: unknown UAV id(s) {unknown}", {}
        unknown_sensors = sorted(set(request.collected_sensor_ids) - self._known_sensors())
        if unknown_sensors:
            more = f" and {len(unknown_sensors) - 5} more" if len(unknown_sensors) > 5 else ""
            return f"collected_sensor_ids: unknown sensor id(s) {unknown_sensors[:5]}{more}", {}
        return None, statuses

    # -- planning -------------------------------------------------------------------------

    @property
    def current_scenario(self) -> Scenario:
        """The scenario, or in a campaign the network as it stood at the latest launch."""
        return self.scenario if self.campaign is None else self.campaign.scenario

    @staticmethod
    def _newest(known: dict[str, UavStatus], statuses: dict[str, UavStatus]) -> dict[str, UavStatus]:
        """``known`` updated with those of ``statuses`` that are not older."""
        for uav_id, s in statuses.items():
            if uav_id not in known or stamp_s(s) >= stamp_s(known[uav_id]):
                known[uav_id] = s
        return known

    def replan(self, out: set[str], collected: set[int], statuses: dict[str, UavStatus]) -> Plan:
        """A new plan for the UAVs not ``out`` from the newest known status of each, with the
        staged sensor updates (kept once the plan is made, dropped with an error if it fails)."""
        known = self._newest(dict(self.latest_status), statuses)  # the request's status only when newer
        added = [*self.added, *self._staged_added.values()]
        died = self.died | self._staged_died
        self._staged_added, self._staged_died = {}, set()
        self._refresh_known()  # without the staged ones until the plan is made
        state = fleet_state(self.scenario, known, out, collected, added, died, self.get_clock().now().nanoseconds * 1e-9,
                            float(self.get_parameter("replan_margin_s").value))
        settings = self.settings(self.get_parameter("replan_time_limit_s").value)
        plan = replan(self.current_scenario, self.plans[-1], state, settings)
        self.added, self.died = added, died
        self._refresh_known()
        with self.store.transaction():
            self.store.put("added", [asdict(x) for x in self.added])
            self.store.put("died", sorted(self.died))
        return plan

    def destroy_node(self) -> None:
        release_held()
        super().destroy_node()


_SETTINGS = ("algorithm", "mode", "seed", "population", "generations", "f_m", "f_c")


def _settings(values: dict[str, object], time_limit: float) -> PlannerSettings:
    return PlannerSettings(SearchSettings(
        algorithm=values["algorithm"], mode=values["mode"], seed=int(values["seed"]),
        population=int(values["population"]), generations=int(values["generations"]),
        f_m=float(values["f_m"]), f_c=float(values["f_c"]), time_limit=float(time_limit) if time_limit > 0 else None))


def _settings_problem(values: dict[str, object]) -> str | None:
    """Why the parameters make no valid PlannerSettings (its ValueError text), or None."""
    try:
        _settings(values, float(values["replan_time_limit_s"]))
    except ValueError as exc:
        return str(exc)
    return None


def main(args=None) -> int:
    from .lifecycle import events_executor, run_node

    return run_node(PlannerNode, "planner", (StoreError,), args, make_executor=events_executor)


if __name__ == "__main__":
    sys.exit(main())
