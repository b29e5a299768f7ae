"""coordinator node: tracks every sensor, detects UAV drop-outs and has the planner re-plan.

Listens to ``/fleet/plan``, every ``/<uav_id>/status`` and ``/<uav_id>/sensor_data``; keeps
the sensor ledger (pending, assigned, collected, abandoned with a reason) and every upload
(who, when, bytes), and publishes the ledger on ``/fleet/progress``. A UAV whose status goes
silent, that reports FAILED or LOST, or that never reports within ``startup_timeout_s`` of the
first plan (of the restart when it had one; nobody flies before it), is dropped: its sensors
are released and ``/planner/replan`` is called for the survivors. A failed read sends its sensor
back to a re-plan (the ledger abandons it after :data:`.core.ledger.MAX_MISSES`). A UAV whose battery falls below what the rest
of its route needs is re-planned (once per plan) a route it can fly, staying in the mission. A dropped UAV that comes back
is flown to the dock by its (empty) route of the re-plan; what it still reads is recorded, and
a survivor's route that holds such a sensor is re-planned (as is one holding a sensor another
live UAV read while a re-plan was made). When a re-plan is needed and the planner has been silent for ``planner_timeout_s``
(no heartbeat on ``/diagnostics``, or the request unanswered), the coordinator re-plans itself
with the planning core (:func:`.core.replan.replan`, collaborative mode, the plan's seed,
``fallback_time_limit_s``): the survivors take the orphaned sensors. That plan is committed and
published as the planner would (:class:`.plan_io.PlanPublishers`, the next plan id); a planner
that comes back adopts it and numbers on from it. When every UAV has landed or
dropped out the mission is finalised: each sensor ends collected or abandoned with a reason.
A plan with a route to fly that arrives after that starts the next sortie of a campaign: the
finished ledger is kept in the store (``sortie_ledger_<first plan id>``: sensor, state, UAV,
reason), a fresh one starts, and only statuses of that plan or later count.

Its state (ledger, uploads, routes, dropped UAVs and why, the last state of each UAV) is in
its mission store, committed before anything is published: a restarted coordinator carries on.
``/diagnostics`` reports the node (planner heard from, ``/clock`` running, re-plans) and each
UAV link (its status rate; WARN when statuses came more than half of ``status_timeout_s`` apart;
a status field left out or a battery above the endurance, :mod:`.core.inputs`). With
``key_file`` set, statuses and sensor data without a valid authentication tag are refused and its
re-plan requests are signed (:mod:`.auth`).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import asdict, replace
from functools import partial

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from uav_fleet_msgs.msg import (
    FleetPlan,
    MissionProgress,
    SensorData,
    SensorNetwork,
    SensorState as SensorStateMsg,
    UavStatus,
)
from uav_fleet_msgs.srv import Replan

from ..core.vehicle import TERMINAL_STATES, VehicleState
from ..core.default_scenario import load_default_scenario
from ..core.inputs import StatusVerdict
from ..core.dropout import FLYING_ROUTE, DropoutDetector, LinkQuality, remaining_route_need
from ..core.ledger import SensorLedger, SensorState
from ..core.pipeline import PlannerSettings
from ..core.plan import Plan, plan_from_json, plan_to_json
from ..core.replan import replan
from ..core.scenario import ScenarioError, Sensor, Uav, load_scenario
from ..core.search import warm_up
from ..core.search.settings import Mode, SearchSettings
from ..mission_store import StoreError, UploadRecord
from . import interfaces as itf
from .diagnostics import DIAGNOSTICS, ERROR, OK, WARN, Diagnostics
from .auth import PARAMETERS as AUTH_PARAMETERS, MessageAuth
from .parameters import Param, declare
from .plan_io import PlanPublishers, fleet_state, plan_from_msg
from .sim_time import ClockWatch
from .state import close_node_store, open_node_store

#: Wall seconds over which a UAV link is judged: a status gap in it longer than half of
#: ``status_timeout_s`` reports the link degraded (WARN); only a whole timeout of silence drops it.
LINK_WINDOW_S = 10.0
#: Wall seconds after a re-plan request beyond which a heartbeat of the planner without its answer
#: means the request was lost (a planner busy re-planning publishes no heartbeat meanwhile).
REPLAN_LOST_S = 2.0


class _KernelLoader:
    """The search's compiled kernels (:func:`.core.search.warm_up`, about 0.5 s from numba's
    cache), loaded once per process in a thread of their own: a coordinator's start is not
    slowed, nor its executor blocked, and no fallback re-plan's time limit is spent on them."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        with self._lock:
            if self._thread is None:
                self._thread = threading.Thread(target=warm_up, name="search-warm-up", daemon=True)
                self._thread.start()

    def wait(self) -> float:
        """Until they are loaded (started now if need be); the seconds waited."""
        self.start()
        started = time.monotonic()
        self._thread.join()
        return time.monotonic() - started


_KERNELS = _KernelLoader()


class CoordinatorNode(Node):
    """The fleet's sensor ledger and drop-out watchdog."""

    PARAMETERS = (
        Param("scenario_file", "", "Scenario YAML; empty = the built-in default"),
        Param("status_timeout_s", 3.0, "Wall seconds of status silence that drop a UAV", 0.1, 3600.0,
              read_only=False),
        Param("startup_timeout_s", 20.0, "Wall seconds after the first plan (or a restart with a plan) within "
              "which every UAV must report, else it is dropped", 0.1, 3600.0),
        Param("battery_margin_s", 30.0, "Battery below the rest of the route's need by more than this drops a UAV",
              0.0, 3600.0, read_only=False),
        Param("planner_timeout_s", 5.0, "Wall seconds without the planner's diagnostics (or a re-plan answer) "
              "that make it silent", 0.1, 3600.0, read_only=False),
        Param("clock_timeout_s", 2.0, "use_sim_time: wall seconds without /clock advancing that make the clock "
              "stopped", 0.1, 3600.0, read_only=False),
        Param("check_rate_hz", 5.0, "Wall-clock rate of drop-out checks and progress", 0.1, 1000.0),
        Param("fallback_replan", True, "Re-plan with the planning core itself (collaborative, the plan's seed) "
              "when a re-plan is needed and the planner has been silent for planner_timeout_s", read_only=False),
        Param("fallback_time_limit_s", 0.5, "Wall-clock budget of a fallback re-plan (s)", 0.01, 600.0,
              read_only=False),
        Param("replan_margin_s", 60.0, "Battery (s) held back per airborne UAV in a fallback re-plan for the "
              "flight while it is computed and sent (as the planner's)", 0.0, 3600.0, read_only=False),
    ) + AUTH_PARAMETERS

    def __init__(self, **kwargs) -> None:
        super().__init__("coordinator", **kwargs)
        declare(self, self.PARAMETERS)
        self.add_post_set_parameters_callback(self._apply_parameters)
        path = self.get_parameter("scenario_file").value
        self.scenario = load_scenario(path) if path else load_default_scenario()
        self.uavs = {u.id: u for u in self.scenario.uavs}
        self.data_bytes = {s.id: int(s.data_bytes) for s in self.scenario.sensors}
        self.margin_s = float(self.get_parameter("battery_margin_s").value)
        self.status_timeout_s = float(self.get_parameter("status_timeout_s").value)
        self.planner_timeout_s = float(self.get_parameter("planner_timeout_s").value)
        self.clock_timeout_s = float(self.get_parameter("clock_timeout_s").value)

        self.store = open_node_store(self)
        records = self.store.records()
        self.ledger = (SensorLedger.restore(records, self.store.get("plan_id", -1)) if records
                       else SensorLedger.from_sensor_ids(s.id for s in self.scenario.sensors))
        #: uav id -> [(x, y, hover_s)] of its route in the latest plan, and the sensors on it
        self.routes: dict[str, list[tuple[float, float, float]]] = {
            u: [tuple(w) for w in ws] for u, ws in self.store.get("routes", {}).items()}
        self.route_sensors: dict[str, list[int]] = self.store.get("route_sensors", {})
        self.dropped: dict[str, str] = {u: d.reason for u, d in self.store.dropped().items()}
        self.last_state: dict[str, int] = self.store.get("last_state", {})
        self.finished = bool(self.store.get("finished", False))
        self.sortie_plan_id = int(self.store.get("sortie_plan_id", 0))  # first plan of the current sortie
        self._replan_wanted = bool(self.store.get("replan_wanted", False))
        plans = self.store.plans()
        self.plan: Plan | None = plan_from_json(plans[-1][1]) if plans else None  # the latest applied
        self.fallback_plan_id = int(self.store.get("fallback_plan_id", -1))  # the latest plan made here
        self._fallback_failed: tuple[int, str] | None = None  # (plan id, why) of a fallback that failed
        network = self.store.get("network", {})
        self.added: list[Sensor] = [Sensor(**s) for s in network.get("added", [])]  # sensors not in the scenario
        self.died: list[int] = list(network.get("died", []))  # scenario sensors dead
        self.latest: dict[str, UavStatus] = {}
        self._seen: dict[str, float] = {}  # uav id -> wall time of its latest status
        self.links = LinkQuality(LINK_WINDOW_S)  # each UAV link's status rate and longest gap
        self._returned: set[str] = set()  # dropped UAVs heard from again
        self.notes: dict[str, str] = {}  # uav id -> what its latest status had left out or capped
        self._capped_told: set[str] = set()  # UAVs whose battery above the endurance was logged
        self.short_of_battery: dict[str, int] = {}  # uav id -> plan whose route it was found short of battery for
        self.detector = DropoutDetector(
            self.status_timeout_s, float(self.get_parameter("startup_timeout_s").value), expected=self.uavs,
            started=time.monotonic() if self.ledger.plan_id >= 0 else math.inf, dropped=self.dropped,
            landed=[u for u, s in self.last_state.items() if s == VehicleState.LANDED])
        self._save()
        self._replan_future = None
        self._replan_started = 0.0
        self._started = time.monotonic()
        self._planner_heard: float | None = None
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._clock_seen = (self.get_clock().now().nanoseconds, time.monotonic())
        self._planner_name = f"{self.get_namespace().rstrip('/')}/planner"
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
                                     itf.STREAM)
            self.create_subscription(SensorData, itf.uav_topic(uav_id, "sensor_data"),
                                     lambda msg, u=uav_id: self.on_sensor_data(u, msg), itf.STREAM)
        self.replan_client = self.create_client(Replan, itf.REPLAN_SERVICE)
        self.plan_out = PlanPublishers(self, self.uavs)
        if self.get_parameter("fallback_replan").value:
            _KERNELS.start()  # loaded beside the executor, for a fallback re-plan
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(self.get_parameter("check_rate_hz").value), self.check, clock=steady)

    def _apply_parameters(self, changed: list) -> None:
        """Apply a runtime change of a timeout or the margin (their ranges were checked on set)."""
        for p in changed:
            if p.name == "status_timeout_s":
                self.status_timeout_s = self.detector.status_timeout_s = float(p.value)
            elif p.name == "battery_margin_s":
                self.margin_s = float(p.value)
            elif p.name == "planner_timeout_s":
                self.planner_timeout_s = float(p.value)
            elif p.name == "clock_timeout_s":
                self.clock_timeout_s = float(p.value)

    # -- state on disk --------------------------------------------------------------------

    def _save(self, **values: object) -> None:
        """Commit the ledger's changes and ``values`` (key -> JSON) in one transaction."""
        with self.store.transaction():
            self.store.save_records(self.ledger.take_changes())
            for key, value in values.items():
                self.store.put(key, value)

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ---------------------------------------------------------------------------

    def on_network(self, msg: SensorNetwork) -> None:
        """The network as the planner last published it: sensors that joined go into the ledger;
        those and the dead ones are kept for a fallback re-plan."""
        known = {s.id for s in self.scenario.sensors}
        added = []
        for s in (s for s in msg.sensors if s.id not in known):
            try:
                added.append(replace(itf.sensor_from_msg(s), alive=bool(s.alive)))
            except ValueError as e:  # that sensor only: the rest of the network stands
                self.get_logger().error(f"fleet/network: ignoring sensor {s.id}: {e}", throttle_duration_sec=2.0)
        died = sorted(int(s.id) for s in msg.sensors if s.id in known and not s.alive)
        for s in msg.sensors:
            if self.ledger.add_sensor(s.id):
                self.data_bytes.setdefault(int(s.id), int(s.data_bytes))
                self.get_logger().info(f"sensor {s.id} joined the network")
        if added != self.added or died != self.died:
            self.added, self.died = added, died
            self._save(network={"added": [asdict(a) for a in added], "died": died})
        else:
            self._save()

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        """The planner's heartbeat; one heard well after a re-plan request went out unanswered
        means the planner spins but never got it (sent to a planner killed and started again):
        ask again at once rather than after ``planner_timeout_s``."""
        if not any(s.name == self._planner_name for s in msg.status):
            return
        self._planner_heard = now = time.monotonic()
        if self._replan_future is not None and now - self._replan_started > REPLAN_LOST_S:
            self.replan_client.remove_pending_request(self._replan_future)
            self._replan_future = None
            self._replan_wanted = True
            self.get_logger().warning(f"the planner is up but did not answer the re-plan sent "
                                      f"{now - self._replan_started:.1f} s ago; asking again")

    def on_plan(self, msg: FleetPlan, plan: Plan | None = None) -> None:
        """Apply a newer plan (``plan``: its core Plan when made here) to the ledger."""
        if msg.plan_id <= self.ledger.plan_id:
            return
        if len(msg.abandoned_sensor_ids) != len(msg.abandoned_reasons):
            self.get_logger().error(f"ignoring plan {msg.plan_id}: abandoned ids and reasons differ in length")
            return
        if self.finished and any(r.waypoints for r in msg.routes):  # a campaign's next sortie: the
            # finished ledger is kept, a fresh one starts (a plan with nothing to fly changes nothing)
            ended = {f"sortie_ledger_{self.sortie_plan_id}": [[r.sensor_id, int(r.state), r.uav_id, r.reason]
                                                               for r in self.ledger.as_rows()]}
            self.ledger = SensorLedger.from_sensor_ids(r.sensor_id for r in self.ledger.as_rows())
            self.finished, self.sortie_plan_id, self.last_state = False, msg.plan_id, {}
            self._save(finished=False, sortie_plan_id=msg.plan_id, last_state={}, **ended)
            self.get_logger().info(f"plan {msg.plan_id} starts a new sortie")
        first = self.ledger.plan_id < 0
        assignments = {r.uav_id: [s for w in r.waypoints for s in w.sensor_ids] for r in msg.routes}
        abandoned = dict(zip(msg.abandoned_sensor_ids, msg.abandoned_reasons))
        for sid in [*abandoned, *(s for ids in assignments.values() for s in ids)]:
            self.ledger.add_sensor(sid)
        try:
            plan = plan or plan_from_msg(msg, self.scenario)
            self.ledger.apply_plan(msg.plan_id, assignments, abandoned)
        except ValueError as e:
            self.get_logger().error(f"ignoring plan {msg.plan_id}: {e}")
            return
        if first:  # nobody flies before the first plan: the start-up timeout counts from here
            self.detector.started = time.monotonic()
        self.routes = {r.uav_id: [(w.position.x, w.position.y, w.departure_s - w.arrival_s) for w in r.waypoints]
                       for r in msg.routes}
        self.route_sensors = {u: list(ids) for u, ids in assignments.items()}
        # sensors read by another UAV (a dropped one, or a live one while the plan was made) are not flown to again
        self._replan_if_taken_from_others()
        self.plan, self._fallback_failed = plan, None
        with self.store.transaction():
            self.store.save_plan(plan.plan_id, plan_to_json(plan, indent=None))
            self._save(plan_id=self.ledger.plan_id, routes=self.routes, route_sensors=self.route_sensors)
        self.get_logger().info(f"plan {msg.plan_id}: {self.ledger.counts()}")
        self.publish_progress()

    def on_status(self, msg: UavStatus, uav: Uav) -> None:
        if self.auth.refused(itf.uav_topic(uav.id, "status"), msg):
            return
        known = {r.sensor_id for r in self.ledger.as_rows()}
        used, verdict = itf.checked_status(msg, uav, self.latest.get(uav.id), known)
        if used is None:
            self.detector.refused(uav.id, verdict.refused, time.monotonic())
            self.get_logger().warning(f"ignoring status: {verdict.refused}", throttle_duration_sec=2.0)
            return
        self._note_fields(uav.id, verdict)
        msg = used
        uav_id = msg.uav_id
        self._seen[uav_id] = time.monotonic()
        self.links.heard(uav_id, self._seen[uav_id])
        # a status from before this sortie's plan reached the UAV: what it read was a former
        # sortie's; its state counts only when this sortie leaves it on the ground
        stale = msg.plan_id < self.sortie_plan_id
        if stale and self.route_sensors.get(uav_id):
            return
        self.latest[uav_id] = msg
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        try:
            owners = {} if stale else self._owners(msg.sensors_collected)
            new = [] if stale else self.ledger.mark_collected(uav_id, msg.sensors_collected, t)
            missed = [(sid, reason) for sid, reason in zip(msg.sensors_missed, msg.missed_reasons)
                      if self.ledger.mark_missed(uav_id, sid, reason, plan_id=msg.plan_id)]
        except ValueError as e:
            self.get_logger().warning(f"status of {uav_id}: {e}", throttle_duration_sec=2.0)
            new, missed = [], []
        state = VehicleState(msg.state)
        with self.store.transaction():
            for sid in new:  # the sensor_data report, when it arrives, replaces these figures
                self.store.add_upload(UploadRecord(sid, uav_id, t, self.data_bytes.get(sid, 0), 0.0, msg.plan_id))
            if self.last_state.get(uav_id) != int(state):
                self.last_state[uav_id] = int(state)
                self.store.put("last_state", self.last_state)
            if uav_id in self.dropped:
                self._came_back(msg)
            self._read_by(uav_id, new, owners)
            if missed and not self.finished:
                self._missed_reads(uav_id, missed)
            self._save()
        # the battery check needs the route the status refers to: the latest plan's
        checkable = state in FLYING_ROUTE and msg.plan_id == self.ledger.plan_id
        self.detector.observe(uav_id, state, msg.battery_s, time.monotonic(),
                              self.route_need(msg) if checkable else None, msg.detail)
        if state in (VehicleState.FAILED, VehicleState.LOST) and uav_id not in self.dropped:
            self.check()  # dropped and re-planned now, not at the next check tick (up to 1/check_rate_hz later)

    def _note_fields(self, uav_id: str, verdict: StatusVerdict) -> None:
        """Report a status's fields left out (throttled) and a battery above the endurance
        (logged once per UAV); both stay on the UAV link's diagnostics (WARN) while they last."""
        for problem in verdict.problems:
            self.get_logger().warning(f"field left out: {problem}", throttle_duration_sec=2.0)
        if verdict.capped and uav_id not in self._capped_told:
            self._capped_told.add(uav_id)
            self.get_logger().warning(verdict.capped)
        self.notes[uav_id] = "; ".join([*verdict.problems, *([verdict.capped] if verdict.capped else [])])

    def on_sensor_data(self, topic_uav: str, msg: SensorData) -> None:
        """An upload report: kept in the ledger with its bytes (only from the UAV's own topic)."""
        if self.auth.refused(itf.uav_topic(topic_uav, "sensor_data"), msg) or msg.uav_id != topic_uav or not msg.ok:
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        try:
            owners = self._owners([msg.sensor_id])
            new = self.ledger.mark_collected(topic_uav, [msg.sensor_id], t)
            self.ledger.note_upload(topic_uav, msg.sensor_id, t, msg.data_bytes)  # the read's own time and bytes
        except ValueError as e:
            self.get_logger().warning(f"sensor_data of {topic_uav}: {e}", throttle_duration_sec=2.0)
            return
        record = self.ledger.get(msg.sensor_id)
        with self.store.transaction():
            self.store.add_upload(UploadRecord(msg.sensor_id, topic_uav, t, msg.data_bytes, msg.upload_s,
                                               record.plan_id), replace=True)
            self._read_by(topic_uav, new, owners)  # this report may come before the status saying so
            self._save()

    def _missed_reads(self, uav_id: str, missed: list[tuple[int, str]]) -> None:
        """Sensors ``uav_id`` failed to read (counted in the ledger) went back to PENDING: a
        re-plan gives them to a UAV again (those the ledger gave up on are abandoned)."""
        again = [sid for sid, _ in missed if self.ledger.get(sid).state == SensorState.PENDING]
        if again:
            self._replan_wanted = True
            self.get_logger().warning(f"{uav_id} could not read sensors {again[:5]}"
                                      f"{' and more' if len(again) > 5 else ''}; re-planning them",
                                      throttle_duration_sec=1.0)
            self.store.put("replan_wanted", True)  # in the caller's transaction

    def _owners(self, sensor_ids) -> dict[int, str]:
        """Sensor id -> the live UAV it is assigned to, for those of ``sensor_ids`` so assigned."""
        owners = {}
        for sid in sensor_ids:
            try:
                r = self.ledger.get(sid)
            except (KeyError, ValueError):  # unknown: mark_collected says so
                continue
            if r.state == SensorState.ASSIGNED and r.uav_id not in self.dropped:
                owners[sid] = r.uav_id
        return owners

    def _replan_if_read_for_others(self, uav_id: str, taken: list[int]) -> None:
        """A live UAV read sensors a later plan gave to another live UAV (the re-plan came while
        it was reading them): re-plan, so that the other one does not fly there for nothing."""
        if taken and not self.finished:
            self.get_logger().warning(f"{uav_id} read sensors {taken[:5]} assigned to another UAV; re-planning")
            self._replan_wanted = True
            self.store.put("replan_wanted", True)

    def _read_by(self, uav_id: str, new: list[int], owners: dict[int, str]) -> None:
        """Sensors ``uav_id`` newly read (``owners``: the live UAV each was assigned to): re-plan
        when one is on another live UAV's route."""
        if uav_id in self.dropped:
            if new:
                self._replan_if_taken_from_others()
        else:
            self._replan_if_read_for_others(uav_id, [sid for sid in new if owners.get(sid, uav_id) != uav_id])

    def _came_back(self, msg: UavStatus) -> None:
        """A dropped UAV reports again: say so once."""
        uav_id = msg.uav_id
        if uav_id not in self._returned and VehicleState(msg.state) not in TERMINAL_STATES:
            self._returned.add(uav_id)
            self.get_logger().warning(
                f"{uav_id} is back after being dropped ({self.dropped[uav_id]}); it takes no part in plan "
                f"{self.ledger.plan_id}, whose empty route sends it to the dock")

    def _replan_if_taken_from_others(self) -> None:
        """Re-plan when a sensor already collected is on the route of a live UAV that did not
        read it (read by a dropped UAV, or by another while the plan was being made)."""
        taken = sorted(sid for u, ids in self.route_sensors.items() if u not in self.dropped for sid in ids
                       if self.ledger.get(sid).state == SensorState.COLLECTED and self.ledger.get(sid).uav_id != u)
        if taken and not self.finished:
            self.get_logger().warning(f"sensors {taken[:5]} on live routes were read by another UAV; re-planning")
            self._replan_wanted = True
            self.store.put("replan_wanted", True)

    def route_need(self, msg: UavStatus) -> float:
        """Battery the rest of the UAV's planned route needs, margin included."""
        uav = self.uavs[msg.uav_id]
        waypoints = self.routes.get(msg.uav_id, [])
        left = waypoints[msg.current_waypoint:] if msg.current_waypoint >= 0 else []
        need = remaining_route_need(msg.pose.position.x, msg.pose.position.y, left,
                                    (self.scenario.dock_x, self.scenario.dock_y), uav.speed_mps, uav.t0_s / 2,
                                    uav.reserve_s, hovering=msg.state == UavStatus.COLLECTING)
        return need - self.margin_s

    # -- periodic -------------------------------------------------------------------------

    def check(self) -> None:
        now = time.monotonic()
        for drop in self.detector.check(now):
            if drop.short:  # still flying: a re-plan gives it a route it can fly (once per plan)
                if self.short_of_battery.get(drop.uav_id) != self.ledger.plan_id and not self.finished:
                    self.short_of_battery[drop.uav_id] = self.ledger.plan_id
                    self._replan_wanted = True
                    self._save(replan_wanted=True)
                    self.get_logger().warning(f"{drop.uav_id}: {drop.reason}; re-planning a route it can fly")
                continue
            self.dropped[drop.uav_id] = drop.reason
            released = self.ledger.release_uav(drop.uav_id, drop.reason)
            self._replan_wanted = True
            with self.store.transaction():
                self.store.drop_uav(drop.uav_id, drop.reason, self.now_s())
                self._save(replan_wanted=True)
            self.get_logger().warning(f"{drop.uav_id} dropped out ({drop.reason}); {len(released)} sensors released, "
                                      f"{len(self.ledger.ids(SensorState.PENDING))} pending for re-planning")
        if self._fallback_due(now):
            self.fallback_replan()
        if self._replan_future is not None and now - self._replan_started > self.planner_timeout_s:
            self.replan_client.remove_pending_request(self._replan_future)
            self._replan_future = None
            self._replan_wanted = True
            self.get_logger().error(f"re-plan unanswered for {now - self._replan_started:.1f} s; asking again")
        if self._replan_wanted and self._replan_future is None and not self.finished:
            self.request_replan()
        if not self.finished and self.mission_over():
            self.finished = True
            why = "" if not self._replan_wanted else "; planner silent, no re-plan" + (
                f" (fallback re-plan failed: {self._fallback_failed[1]})" if self._fallback_failed else "")
            ended = self.ledger.finalize("mission ended" + why)
            self._save(finished=True)
            self.get_logger().info(f"mission finished: {self.ledger.counts()}; {len(ended)} sensors abandoned at the end")
        self.report_health(now)
        self.publish_progress()

    def mission_over(self) -> bool:
        """Every UAV of the fleet has landed, dropped out or stays on the ground with an empty
        route, and no re-plan is under way or wanted (unless the planner is silent); a dropped
        UAV that came back must land or go silent again first."""
        now = time.monotonic()
        if self._replan_future is not None or self.ledger.plan_id < 0 or \
                (self._replan_wanted and not self._planner_silent(now)):
            return False
        for uav_id in self.uavs:
            state = self.last_state.get(uav_id)
            terminal = state is not None and VehicleState(state) in TERMINAL_STATES
            if uav_id in self.dropped:
                if not terminal and now - self._seen.get(uav_id, -1e9) <= self.status_timeout_s:
                    return False  # back and still flying
            elif not terminal and not (state == VehicleState.IDLE and not self.route_sensors.get(uav_id)):
                return False  # flying, or on the ground with a route still to fly
        return True

    def _fallback_due(self, now: float) -> bool:
        """A re-plan is needed, the planner has been silent for ``planner_timeout_s`` (or left the
        request that long unanswered) and the fallback is on and has not failed on this plan."""
        unanswered = self._replan_future is not None and now - self._replan_started > self.planner_timeout_s
        return (bool(self.get_parameter("fallback_replan").value) and not self.finished and self.plan is not None
                and (self._replan_wanted or self._replan_future is not None)
                and (self._planner_silent(now) or unanswered)
                and (self._fallback_failed is None or self._fallback_failed[0] != self.ledger.plan_id))

    def fallback_replan(self) -> None:
        """Re-plan in the planner's place (the collaborative mode: survivors with battery to spare
        take the sensors the others leave), commit the plan, publish it as the planner does."""
        if self._replan_future is not None:
            self.replan_client.remove_pending_request(self._replan_future)
            self._replan_future = None
        waited = _KERNELS.wait()
        if waited > 0.01:
            self.get_logger().info(f"fallback re-plan waited {waited:.2f} s for the search's kernels to load")
        started = time.monotonic()
        state = fleet_state(self.scenario, self.latest, set(self.dropped), self.ledger.ids(SensorState.COLLECTED),
                            self.added, self.died, self.now_s(), float(self.get_parameter("replan_margin_s").value))
        settings = PlannerSettings(SearchSettings(
            algorithm=self.plan.algorithm, mode=Mode.COLLABORATIVE, seed=self.plan.seed,
            time_limit=float(self.get_parameter("fallback_time_limit_s").value)))
        try:
            plan = replan(self.scenario, self.plan, state, settings)
        except (ScenarioError, ValueError) as e:
            self._fallback_failed = (self.ledger.plan_id, str(e))
            self.get_logger().error(f"planner silent and the fallback re-plan failed: {e}")
            return
        self._replan_wanted = False
        self.fallback_plan_id = plan.plan_id
        self.store.put("fallback_plan_id", plan.plan_id)
        sensors = [*self.scenario.sensors, *self.added]
        died = set(self.died)
        sensors = [replace(s, alive=False) if s.id in died else s for s in sensors]
        msg = self.plan_out.publish(self.scenario, plan, self.get_clock().now().to_msg(), sensors)
        self.get_logger().warning(
            f"planner silent: fallback plan {plan.plan_id} by the coordinator in {time.monotonic() - started:.3f} s: "
            f"{len(plan.visited_sensors)} sensors on the routes of {sum(u.alive for u in plan.uavs)} UAVs, "
            f"{len(plan.abandoned)} abandoned")
        self.on_plan(msg, plan)
        self._save(replan_wanted=self._replan_wanted)

    def _planner_silent(self, now: float) -> bool:
        """No planner diagnostics for ``planner_timeout_s`` (or none at all since the start)."""
        heard = self._started if self._planner_heard is None else self._planner_heard
        return now - heard > self.planner_timeout_s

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
            reason="; ".join(f"{u}: {r}" for u, r in sorted(self.dropped.items())) or "a route to shorten or re-check",
        )
        self._replan_started = time.monotonic()
        self._replan_future = self.replan_client.call_async(self.auth.sign(request))
        self._replan_future.add_done_callback(self.on_replan_done)

    def on_replan_done(self, future) -> None:
        if future is not self._replan_future:
            return  # given up on already
        self._replan_future = None
        try:
            response = future.result()
        except Exception as e:  # the service call itself failed
            self.get_logger().error(f"re-plan call failed: {e}")
            self._replan_wanted = True
            return
        latency = time.monotonic() - self._replan_started
        if response.success:
            self.get_logger().info(f"re-planned in {latency:.3f} s: {response.message}")
            self.on_plan(response.plan)
            self._save(replan_wanted=self._replan_wanted)
        else:
            self.get_logger().error(f"planner refused the re-plan: {response.message}")

    def report_health(self, now: float) -> None:
        """The node's and each UAV link's diagnostics; problems are logged when they start."""
        problems = []
        if self.fallback_plan_id == self.ledger.plan_id >= 0 and self._planner_silent(now):
            problems.append(f"planner silent: fallback plan {self.fallback_plan_id} by the coordinator")
        elif self._planner_heard is None:
            if now - self._started > self.planner_timeout_s and self.ledger.plan_id < 0:
                problems.append(f"planner not heard from in {now - self._started:.0f} s")
        elif now - self._planner_heard > self.planner_timeout_s:
            problems.append(f"planner silent for {now - self._planner_heard:.1f} s")
        if self._sim_time:
            ns = self.get_clock().now().nanoseconds
            if ns != self._clock_seen[0]:
                self._clock_seen = (ns, now)
            elif ns > 0 and now - self._clock_seen[1] > self.clock_timeout_s:
                problems.append(f"/clock stopped at {ns * 1e-9:.1f} s for {now - self._clock_seen[1]:.1f} s")
        counts = self.ledger.counts()
        summary = (f"plan {self.ledger.plan_id}: {counts['collected']} collected, {counts['assigned']} assigned, "
                   f"{counts['pending']} pending, {counts['abandoned']} abandoned"
                   + ("; mission finished" if self.finished else ""))
        level = ERROR if problems and self._replan_wanted else WARN if problems else OK
        if problems and self.diagnostics.level() != level:
            if level == ERROR:
                self.get_logger().error("; ".join(problems))
            else:
                self.get_logger().warning("; ".join(problems))
        self.diagnostics.set(level, "; ".join(problems) or summary, **counts)
        for uav_id in self.uavs:
            status, seen = self.latest.get(uav_id), self._seen.get(uav_id)
            if uav_id in self.dropped:
                back = " (reporting again)" if seen is not None and now - seen <= self.status_timeout_s else ""
                self.diagnostics.set(WARN, f"dropped: {self.dropped[uav_id]}{back}", link=uav_id)
            elif status is None:
                self.diagnostics.set(WARN, f"no status yet ({now - self._started:.0f} s)", link=uav_id)
            else:
                rate, gap = self.links.quality(uav_id, now)
                degraded = gap > self.status_timeout_s / 2
                note = self.notes.get(uav_id, "")
                self.diagnostics.set(WARN if degraded or note else OK,
                                     f"{VehicleState(status.state).name}, battery {status.battery_s:.0f} s, "
                                     f"status {now - seen:.1f} s ago, {rate:.1f}/s"
                                     + (f": link degraded, statuses {gap:.1f} s apart" if degraded else "")
                                     + (f"; {note}" if note else ""),
                                     link=uav_id, plan_id=status.plan_id, rate_hz=round(rate, 2),
                                     longest_gap_s=round(gap, 2))

    def publish_progress(self) -> None:
        counts = self.ledger.counts()
        rows = [SensorStateMsg(sensor_id=r.sensor_id, state=int(r.state), uav_id=r.uav_id,
                               reason=r.reason or r.note, read_s=r.time, data_bytes=r.data_bytes)
                for r in self.ledger.as_rows()]
        self.progress_pub.publish(MissionProgress(
            header=itf.header(self.get_clock().now().to_msg()), plan_id=max(self.ledger.plan_id, 0),
            total=len(rows), pending=counts["pending"], assigned=counts["assigned"], collected=counts["collected"],
            abandoned=counts["abandoned"], active_uavs=[u for u in self.uavs if u not in self.dropped],
            dropped_uavs=sorted(self.dropped), sensors=rows, finished=self.finished))

    def destroy_node(self) -> None:
        close_node_store(self)
        super().destroy_node()


def main(args=None) -> int:
    from .lifecycle import run_node

    return run_node(CoordinatorNode, "coordinator", (StoreError,), args)


if __name__ == "__main__":
    sys.exit(main())
