"""The mission monitor: the coordinator's rules, ROS-free.

It takes the fleet's events — a UAV status (:class:`Status`), a read report, a refused status,
a plan, the network, the planner heard from, the outcome of a re-plan, a clock tick — and
returns actions (:class:`Action`): re-plan, drop this UAV with a reason, record an upload,
re-plan locally in the silent planner's place, the mission finished, a line to log. It owns
the sensor ledger (:mod:`.ledger`), the drop-out detector (:mod:`.dropout`) and what a
restarted coordinator needs to carry on: :meth:`MissionMonitor.take_saves` gives the values
to commit (keys of :data:`SAVED_KEYS`) beside the ledger's changed records.

The rules:

* a UAV silent for ``status_timeout_s``, reporting FAILED or LOST, or never heard of within
  ``startup_timeout_s`` of the first plan is dropped: its sensors go back to PENDING and a
  re-plan is wanted (:class:`DropUav`); one whose battery is below what the rest of its route
  needs (:meth:`MissionMonitor.route_need`, less ``battery_margin_s``) is re-planned once per plan;
* a failed read sends its sensor back to a re-plan (the ledger abandons it after
  :data:`.ledger.MAX_MISSES` misses);
* a live UAV reading a sensor another live UAV's newer route holds, a dropped UAV reading one
  still on a live route, or a plan holding one another UAV has read, makes the routes re-planned;
* a re-plan request unanswered for ``planner_timeout_s``, or one the planner's heartbeat shows it
  never got (:data:`REPLAN_LOST_S`), is asked again; a planner silent that long, with a re-plan
  wanted, is replaced by a local re-plan (:class:`FallbackReplan`, once per plan when it fails);
* every UAV landed, dropped or left on the ground with nothing to fly, and no re-plan under way,
  finishes the mission: every sensor ends collected or abandoned with a reason;
* a plan with a route to fly after that starts the next sortie: the finished ledger is saved
  (``sortie_ledger_<first plan id>``), a fresh one starts, and statuses of an older plan count
  only for a UAV this sortie leaves on the ground.

:meth:`MissionMonitor.health` words the node's and each UAV link's diagnostics (the planner
silent, the simulated clock stopped, a link's status rate and gaps). Times (``now``) are wall seconds of a monotonic clock; a status's ``t`` is mission time.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Collection, Iterable, Mapping, Sequence

from ..plan import Plan
from ..scenario import Scenario, Sensor
from ..vehicle import TERMINAL_STATES, VehicleState
from .dropout import FLYING_ROUTE, DropoutDetector, LinkQuality, remaining_route_need
from .ledger import SensorLedger, SensorRecord, SensorState

#: Wall seconds over which a UAV link is judged: a status gap in it longer than half of
#: ``status_timeout_s`` reports the link degraded (WARN); only a whole timeout of silence drops it.
LINK_WINDOW_S = 10.0
#: Wall seconds after a re-plan request beyond which a heartbeat of the planner without its answer
#: means the request was lost (a planner busy re-planning publishes no heartbeat meanwhile).
REPLAN_LOST_S = 2.0
#: Wall seconds between two publications of the progress while only reads (or misses) change the
#: ledger: the whole ledger goes out each time (5,000 rows at the check rate kept the coordinator
#: too busy to read the statuses as they came). A new plan, a drop-out or the end goes out at once.
PROGRESS_PERIOD_S = 1.0
#: The values the monitor saves (:meth:`MissionMonitor.take_saves`) and restores from, beside the
#: ledger's records, the dropped UAVs and the latest plan.
SAVED_KEYS = ("plan_id", "routes", "route_sensors", "last_state", "finished", "sortie_plan_id", "replan_wanted",
              "fallback_plan_id", "network")


def _setting(default: float | bool, description: str, low: float | None = None, high: float | None = None,
             live: bool = True) -> Any:
    """A :class:`MonitorSettings` field: its default, meaning, inclusive range and whether a change
    applies while the mission runs (the coordinator's parameter of the same name is declared so)."""
    return field(default=default, metadata={"description": description, "low": low, "high": high, "live": live})


@dataclass(frozen=True)
class MonitorSettings:
    """The coordinator's timeouts and margins (seconds), whether it may re-plan itself and with
    what budget; each field's range is checked on construction."""

    status_timeout_s: float = _setting(3.0, "Wall seconds of status silence that drop a UAV", 0.1, 3600.0)
    startup_timeout_s: float = _setting(20.0, "Wall seconds after the first plan (or a restart with a plan) within "
                                        "which every UAV must report, else it is dropped", 0.1, 3600.0, live=False)
    battery_margin_s: float = _setting(30.0, "Battery below the rest of the route's need by more than this drops a "
                                       "UAV", 0.0, 3600.0)
    planner_timeout_s: float = _setting(5.0, "Wall seconds without the planner's diagnostics (or a re-plan answer) "
                                        "that make it silent", 0.1, 3600.0)
    clock_timeout_s: float = _setting(2.0, "use_sim_time: wall seconds without /clock advancing that make the clock "
                                      "stopped", 0.1, 3600.0)
    fallback_replan: bool = _setting(True, "Re-plan with the planning core itself (collaborative, the plan's seed) "
                                     "when a re-plan is needed and the planner has been silent for planner_timeout_s")
    fallback_time_limit_s: float = _setting(0.5, "Wall-clock budget of a fallback re-plan (s)", 0.01, 600.0)
    replan_margin_s: float = _setting(60.0, "Battery (s) held back per airborne UAV in a fallback re-plan for the "
                                      "flight while it is computed and sent (as the planner's)", 0.0, 3600.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            low, high, value = f.metadata["low"], f.metadata["high"], getattr(self, f.name)
            if low is not None and not low <= value <= high:
                raise ValueError(f"{f.name}: must be in [{low:g}, {high:g}], got {value}")


@dataclass(frozen=True)
class Status:
    """One UAV status as the monitor reads it (after the coordinator's input checks)."""

    uav_id: str
    state: VehicleState
    plan_id: int
    t: float  # mission s
    x: float
    y: float
    battery_s: float
    current_waypoint: int = -1
    collected: tuple[int, ...] = ()
    missed: tuple[tuple[int, str], ...] = ()  # (sensor id, why)
    detail: str = ""
    problems: tuple[str, ...] = ()  # fields the input checks left out
    capped: str = ""  # the battery above the endurance the input checks capped, if so

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", VehicleState(self.state))

    @property
    def note(self) -> str:
        """What the input checks found, for the link's health."""
        return "; ".join([*self.problems, *([self.capped] if self.capped else [])])


class Action:
    """What the coordinator must do after an event."""


@dataclass(frozen=True)
class Note(Action):
    """A line to log: ``level`` is info, warning or error; one of the same key within
    ``throttle_s`` of the last one logged is dropped."""

    level: str
    text: str
    throttle_s: float = 0.0
    key: str = ""  # throttled notes of one key share the throttle (default: the text)


@dataclass(frozen=True)
class KeepStatus(Action):
    """The status counts: it is now the UAV's latest."""

    uav_id: str


@dataclass(frozen=True)
class Upload(Action):
    """A read to record: ``measured`` (the UAV's upload report) replaces an estimate from a status."""

    sensor_id: int
    uav_id: str
    t: float
    data_bytes: int
    upload_s: float
    plan_id: int
    measured: bool


@dataclass(frozen=True)
class DropUav(Action):
    """``uav_id`` is out of the mission, why; ``released``: its sensors back to PENDING."""

    uav_id: str
    reason: str
    released: tuple[int, ...]


@dataclass(frozen=True)
class PlanApplied(Action):
    """``plan`` is the ledger's now: keep it and publish the progress."""

    plan: Plan


@dataclass(frozen=True)
class RequestReplan(Action):
    """Ask the planner for a re-plan (then :meth:`MissionMonitor.replan_sent`), with the latest
    statuses of the UAVs ``reporting`` (those still in the mission)."""

    dropped: tuple[str, ...]
    collected: tuple[int, ...]
    reason: str
    reporting: tuple[str, ...] = ()


@dataclass(frozen=True)
class CancelReplan(Action):
    """Give up on the re-plan request under way."""


@dataclass(frozen=True)
class FallbackReplan(Action):
    """The planner is silent: re-plan locally (then :meth:`~MissionMonitor.fallback_made` or
    :meth:`~MissionMonitor.fallback_failed`), giving up on any request under way. The re-plan
    starts from ``previous`` (the latest plan) and the UAVs' latest statuses, those ``out`` dead,
    the sensors ``collected`` read, the network's ``added`` and ``died``; it keeps ``margin_s`` of
    battery per airborne UAV back and searches for ``time_limit_s``."""

    previous: Plan
    out: frozenset[str]
    collected: tuple[int, ...]
    added: tuple[Sensor, ...]
    died: tuple[int, ...]
    margin_s: float
    time_limit_s: float


@dataclass(frozen=True)
class CheckNow(Action):
    """Run the periodic check now (a UAV reported FAILED or LOST)."""


@dataclass(frozen=True)
class MissionFinished(Action):
    """Every UAV is done: ``abandoned`` are the sensors the end abandoned."""

    abandoned: tuple[int, ...]


@dataclass(frozen=True)
class LinkHealth:
    """One UAV link's diagnostics: ``level`` ok, warn or error."""

    uav_id: str
    level: str
    message: str
    values: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Health:
    """The coordinator's diagnostics: its level and message, the ledger's counts and each link."""

    level: str
    message: str
    counts: dict[str, int]
    links: tuple[LinkHealth, ...]
    note: Note | None = None  # the problems, to log when they start (the level changed)


class MissionMonitor:
    """The mission's state and rules; every event method returns the actions it calls for.

    ``saved`` (keys of :data:`SAVED_KEYS`), ``records``, ``dropped`` (uav id -> reason) and
    ``plan`` are what an earlier run saved; a fresh mission has none of them.
    """

    def __init__(self, scenario: Scenario, settings: MonitorSettings, now: float,
                 saved: Mapping[str, Any] | None = None, records: Sequence[SensorRecord] = (),
                 dropped: Mapping[str, str] | None = None, plan: Plan | None = None) -> None:
        saved = dict(saved or {})
        self.scenario, self.settings = scenario, settings
        self.uavs = {u.id: u for u in scenario.uavs}
        self.data_bytes = {s.id: int(s.data_bytes) for s in scenario.sensors}
        self.ledger = (SensorLedger.restore(records, saved.get("plan_id", -1)) if records
                       else SensorLedger.from_sensor_ids(s.id for s in scenario.sensors))
        #: uav id -> [(x, y, hover_s)] of its route in the latest plan, and the sensors on it
        self.routes = {u: [tuple(w) for w in ws] for u, ws in saved.get("routes", {}).items()}
        self.route_sensors: dict[str, list[int]] = dict(saved.get("route_sensors", {}))
        self.dropped: dict[str, str] = dict(dropped or {})
        self.last_state: dict[str, int] = dict(saved.get("last_state", {}))
        self.finished = bool(saved.get("finished", False))
        self.sortie_plan_id = int(saved.get("sortie_plan_id", 0))  # first plan of the current sortie
        self.replan_wanted = bool(saved.get("replan_wanted", False))
        self.plan = plan  # the latest applied
        self.fallback_plan_id = int(saved.get("fallback_plan_id", -1))  # the latest plan made here
        self.fallback_failure: tuple[int, str] | None = None  # (plan id, why) of a fallback that failed
        network = saved.get("network", {})
        self.added = [Sensor(**s) for s in network.get("added", [])]  # sensors not in the scenario
        self.died: list[int] = list(network.get("died", []))  # scenario sensors dead
        self.latest: dict[str, Status] = {}
        self.seen: dict[str, float] = {}  # uav id -> wall time of its latest status
        self.unreported: dict[int, float] = {}  # sensor id -> wall time a status said it was read, no upload report yet
        self.links = LinkQuality(LINK_WINDOW_S)
        self.short_of_battery: dict[str, int] = {}  # uav id -> plan whose route it was found short of battery for
        self.detector = DropoutDetector(
            settings.status_timeout_s, settings.startup_timeout_s, expected=self.uavs,
            started=now if self.ledger.plan_id >= 0 else math.inf, dropped=self.dropped,
            landed=[u for u, s in self.last_state.items() if s == VehicleState.LANDED])
        self.asked: float | None = None  # wall time of the re-plan request under way
        self.started = now
        self.planner_seen: float | None = None  # wall time of the planner's latest heartbeat
        self._level: str | None = None  # the latest health level
        self._clock: tuple[int, float] | None = None  # (ns, wall time) of the simulated clock's latest change
        self._returned: set[str] = set()  # dropped UAVs heard from again
        self._capped_told: set[str] = set()  # UAVs whose battery above the endurance was told
        self._saves: dict[str, Any] = {}
        self._progress: tuple[int, int, int, bool, int] | None = None  # what the latest progress published
        self._progress_at = -math.inf  # and when (wall s)

    def configure(self, **changes: object) -> None:
        """Change settings at run time (:class:`MonitorSettings` fields)."""
        self.settings = replace(self.settings, **changes)
        self.detector.status_timeout_s = self.settings.status_timeout_s

    def take_saves(self) -> dict[str, Any]:
        """The values (JSON) changed since the last call, to commit with the ledger's changes."""
        saves, self._saves = self._saves, {}
        return saves

    def _save(self, **values: Any) -> None:
        self._saves.update(values)

    def progress_due(self, now: float) -> bool:
        """Whether the progress is to be published now (then :meth:`progress_published`): the first
        time; a new plan, a new drop-out or the end at once; any other change of the ledger at most
        every :data:`PROGRESS_PERIOD_S`; nothing changed: not at all (the topic is latched)."""
        if self._progress is None:
            return True
        version, plan_id, dropped, finished, ledger = self._progress
        if (version, ledger) == (self.ledger.version, id(self.ledger)) and dropped == len(self.dropped) \
                and finished == self.finished:
            return False
        urgent = (plan_id, dropped, finished) != (self.ledger.plan_id, len(self.dropped), self.finished)
        return urgent or now - self._progress_at >= PROGRESS_PERIOD_S

    def progress_published(self, now: float) -> None:
        """The progress of the ledger as it is went out at ``now``."""
        self._progress = (self.ledger.version, self.ledger.plan_id, len(self.dropped), self.finished, id(self.ledger))
        self._progress_at = now

    def _want_replan(self) -> None:
        self.replan_wanted = True
        self._save(replan_wanted=True)

    # -- events ---------------------------------------------------------------------------

    def on_network(self, sensors: Iterable[tuple[int, int]], added: list[Sensor], died: list[int]) -> list[Action]:
        """The network as the planner published it: ``sensors`` (id, data bytes) join the ledger;
        ``added`` (not in the scenario) and the ``died`` are kept for a local re-plan."""
        notes: list[Action] = []
        for sid, data_bytes in sensors:
            if self.ledger.add_sensor(sid):
                self.data_bytes.setdefault(int(sid), int(data_bytes))
                notes.append(Note("info", f"sensor {sid} joined the network"))
        if added != self.added or died != self.died:
            self.added, self.died = list(added), list(died)
            self._save(network={"added": [asdict(a) for a in added], "died": died})
        return notes

    def is_new(self, plan_id: int) -> bool:
        """Whether a plan numbered ``plan_id`` is newer than the ledger's (else it is ignored)."""
        return plan_id > self.ledger.plan_id

    def known_sensors(self) -> Collection[int]:
        """The sensors of the ledger (ids looked up, not copied): a status naming another is left out of it."""
        return self.ledger

    def on_plan(self, plan: Plan, assignments: Mapping[str, list[int]], abandoned: Mapping[int, str],
                routes: Mapping[str, list[tuple[float, float, float]]], now: float) -> list[Action]:
        """A plan: ``assignments`` uav id -> its sensors in order, ``abandoned`` sensor -> why,
        ``routes`` uav id -> [(x, y, hover_s)]. Ignored unless :meth:`is_new`."""
        if not self.is_new(plan.plan_id):
            return []
        actions: list[Action] = []
        if self.finished and any(routes.values()):  # a campaign's next sortie (nothing to fly changes nothing)
            self._save(**{f"sortie_ledger_{self.sortie_plan_id}": [[r.sensor_id, int(r.state), r.uav_id, r.reason]
                                                                   for r in self.ledger.as_rows()]})
            self.ledger = SensorLedger.from_sensor_ids(r.sensor_id for r in self.ledger.as_rows())
            self.finished, self.sortie_plan_id, self.last_state = False, plan.plan_id, {}
            self._save(finished=False, sortie_plan_id=plan.plan_id, last_state={})
            actions.append(Note("info", f"plan {plan.plan_id} starts a new sortie"))
        first = self.ledger.plan_id < 0
        for sid in [*abandoned, *(s for ids in assignments.values() for s in ids)]:
            self.ledger.add_sensor(sid)
        try:
            self.ledger.apply_plan(plan.plan_id, assignments, abandoned)
        except ValueError as e:
            return [*actions, Note("error", f"ignoring plan {plan.plan_id}: {e}")]
        if first:  # nobody flies before the first plan: the start-up timeout counts from here
            self.detector.started = now
        self.routes = {u: list(ws) for u, ws in routes.items()}
        self.route_sensors = {u: list(ids) for u, ids in assignments.items()}
        # sensors read by another UAV (a dropped one, or a live one while the plan was made) are not flown to again
        actions += self._replan_if_taken_from_others()
        self.plan, self.fallback_failure = plan, None
        self._save(plan_id=self.ledger.plan_id, routes=self.routes, route_sensors=self.route_sensors)
        return [*actions, PlanApplied(plan), Note("info", f"plan {plan.plan_id}: {self.ledger.counts()}")]

    def refused(self, uav_id: str, why: str, now: float) -> list[Action]:
        """A status of ``uav_id`` the input checks refused as a whole."""
        self.detector.refused(uav_id, why, now)
        return [Note("warning", f"ignoring status: {why}", 2.0, "refused")]

    def on_status(self, status: Status, now: float) -> list[Action]:
        """A UAV status: reads and misses into the ledger, its state, the drop-out watch."""
        uav_id = status.uav_id
        self.seen[uav_id] = now
        self.links.heard(uav_id, now)
        # a status from before this sortie's plan reached the UAV: what it read was a former
        # sortie's; its state counts only when this sortie leaves it on the ground
        stale = status.plan_id < self.sortie_plan_id
        if stale and self.route_sensors.get(uav_id):
            return []
        self.latest[uav_id] = status
        actions: list[Action] = [KeepStatus(uav_id), *(Note("warning", f"field left out: {p}", 2.0, "field")
                                                       for p in status.problems)]
        if status.capped and uav_id not in self._capped_told:  # said once per UAV
            self._capped_told.add(uav_id)
            actions.append(Note("warning", status.capped))
        try:
            owners = {} if stale else self._owners(status.collected)
            new = [] if stale else self.ledger.mark_collected(uav_id, status.collected, status.t)
            missed = [(sid, why) for sid, why in status.missed
                      if self.ledger.mark_missed(uav_id, sid, why, plan_id=status.plan_id)]
        except ValueError as e:
            actions.append(Note("warning", f"status of {uav_id}: {e}", 2.0, "status"))
            new, missed = [], []
        # the sensor_data report, when it arrives, replaces these figures
        self.unreported.update((sid, now) for sid in new if self.ledger.get(sid).data_bytes < 0)
        actions += [Upload(sid, uav_id, status.t, self.data_bytes.get(sid, 0), 0.0, status.plan_id, False)
                    for sid in new]
        if self.last_state.get(uav_id) != int(status.state):
            self.last_state[uav_id] = int(status.state)
            self._save(last_state=dict(self.last_state))
        if uav_id in self.dropped and uav_id not in self._returned and status.state not in TERMINAL_STATES:
            self._returned.add(uav_id)
            actions.append(Note("warning", f"{uav_id} is back after being dropped ({self.dropped[uav_id]}); it takes no "
                                           f"part in plan {self.ledger.plan_id}, whose empty route sends it to the dock"))
        actions += self._read_by(uav_id, new, owners)
        again = [sid for sid, _ in missed if self.ledger.get(sid).state == SensorState.PENDING]
        if again and not self.finished:  # a re-plan gives them to a UAV again (abandoned ones are not)
            self._want_replan()
            actions.append(Note("warning", f"{uav_id} could not read sensors {again[:5]}"
                                           f"{' and more' if len(again) > 5 else ''}; re-planning them", 1.0, "missed"))
        # the battery check needs the route the status refers to: the latest plan's
        checkable = status.state in FLYING_ROUTE and status.plan_id == self.ledger.plan_id
        self.detector.observe(uav_id, status.state, status.battery_s, now,
                              self.route_need(status) if checkable else None, status.detail)
        if status.state in (VehicleState.FAILED, VehicleState.LOST) and uav_id not in self.dropped:
            actions.append(CheckNow())  # dropped and re-planned now, not at the next check tick
        return actions

    def on_read(self, uav_id: str, sensor_id: int, t: float, data_bytes: int, upload_s: float, ok: bool = True,
                reported_by: str | None = None) -> list[Action]:
        """An upload report on ``uav_id``'s topic: the read with its own time and bytes. Only a read
        that succeeded (``ok``; a failed one is back in the UAV's statuses as missed) reported by
        that UAV itself (``reported_by``, when the report names one) counts."""
        if not ok or reported_by not in (None, uav_id):
            return []
        try:
            owners = self._owners([sensor_id])
            new = self.ledger.mark_collected(uav_id, [sensor_id], t)
            if self.ledger.note_upload(uav_id, sensor_id, t, data_bytes):
                self.unreported.pop(sensor_id, None)
        except ValueError as e:
            return [Note("warning", f"sensor_data of {uav_id}: {e}", 2.0, "sensor_data")]
        upload = Upload(sensor_id, uav_id, t, data_bytes, upload_s, self.ledger.get(sensor_id).plan_id, True)
        return [upload, *self._read_by(uav_id, new, owners)]  # this report may come before the status saying so

    def planner_heard(self, now: float) -> list[Action]:
        """The planner's heartbeat; one heard well after a re-plan request went out unanswered
        means the planner spins but never got it: ask again at once."""
        self.planner_seen = now
        if self.asked is None or now - self.asked <= REPLAN_LOST_S:
            return []
        waited, self.asked, self.replan_wanted = now - self.asked, None, True
        return [CancelReplan(), Note("warning", f"the planner is up but did not answer the re-plan sent "
                                                f"{waited:.1f} s ago; asking again")]

    def replan_sent(self, now: float) -> None:
        """The :class:`RequestReplan` went out at ``now``."""
        self.replan_wanted, self.asked = False, now

    def replan_answered(self, outcome: str, message: str, now: float) -> list[Action]:
        """The request's ``outcome`` at ``now``: ``planned`` (its plan goes to :meth:`on_plan`
        next), ``refused`` by the planner, or ``failed`` (the call itself: ask again)."""
        took, self.asked = now - (self.asked or now), None
        if outcome == "failed":
            self.replan_wanted = True
            return [Note("error", f"re-plan call failed: {message}")]
        if outcome == "refused":
            return [Note("error", f"planner refused the re-plan: {message}")]
        self._save(replan_wanted=self.replan_wanted)
        return [Note("info", f"re-planned in {took:.3f} s: {message}")]

    def fallback_made(self, plan: Plan, took_s: float) -> list[Action]:
        """The local re-plan gave ``plan`` in ``took_s`` (publish it, then :meth:`on_plan`)."""
        self.replan_wanted, self.fallback_plan_id = False, plan.plan_id
        self._save(fallback_plan_id=plan.plan_id, replan_wanted=False)
        return [Note("warning", f"planner silent: fallback plan {plan.plan_id} by the coordinator in {took_s:.3f} s: "
                                f"{len(plan.visited_sensors)} sensors on the routes of "
                                f"{sum(u.alive for u in plan.uavs)} UAVs, {len(plan.abandoned)} abandoned")]

    def fallback_failed(self, why: str) -> list[Action]:
        """The local re-plan failed on the current plan: not tried again on it."""
        self.fallback_failure = (self.ledger.plan_id, why)
        return [Note("error", f"planner silent and the fallback re-plan failed: {why}")]

    def tick(self, now: float) -> list[Action]:
        """The periodic check: drop-outs, short batteries, the re-plan to ask for or make locally."""
        actions: list[Action] = []
        for drop in self.detector.check(now):
            if drop.short:  # still flying: a re-plan gives it a route it can fly (once per plan)
                if self.short_of_battery.get(drop.uav_id) != self.ledger.plan_id and not self.finished:
                    self.short_of_battery[drop.uav_id] = self.ledger.plan_id
                    self._want_replan()
                    actions.append(Note("warning", f"{drop.uav_id}: {drop.reason}; re-planning a route it can fly"))
                continue
            self.dropped[drop.uav_id] = drop.reason
            released = self.ledger.release_uav(drop.uav_id, drop.reason)
            self._want_replan()
            actions += [DropUav(drop.uav_id, drop.reason, tuple(released)), Note(
                "warning", f"{drop.uav_id} dropped out ({drop.reason}); {len(released)} sensors released, "
                           f"{len(self.ledger.ids(SensorState.PENDING))} pending for re-planning")]
        if self._fallback_due(now):
            self.asked = None
            return [*actions, FallbackReplan(
                self.plan, frozenset(self.dropped), tuple(self.ledger.ids(SensorState.COLLECTED)), tuple(self.added),
                tuple(self.died), self.settings.replan_margin_s, self.settings.fallback_time_limit_s)]
        if self.asked is not None and now - self.asked > self.settings.planner_timeout_s:
            waited, self.asked, self.replan_wanted = now - self.asked, None, True
            actions += [CancelReplan(), Note("error", f"re-plan unanswered for {waited:.1f} s; asking again")]
        if self.replan_wanted and self.asked is None and not self.finished:
            actions.append(RequestReplan(
                tuple(sorted(self.dropped)), tuple(self.ledger.ids(SensorState.COLLECTED)),
                "; ".join(f"{u}: {r}" for u, r in sorted(self.dropped.items())) or "a route to shorten or re-check",
                tuple(sorted(u for u in self.latest if u not in self.dropped))))
        return actions

    def finish_if_over(self, now: float) -> list[Action]:
        """Finish the mission when :meth:`mission_over` (after the tick's actions were taken)."""
        if self.finished or not self.mission_over(now):
            return []
        self.finished = True
        why = "" if not self.replan_wanted else "; planner silent, no re-plan" + (
            f" (fallback re-plan failed: {self.fallback_failure[1]})" if self.fallback_failure else "")
        ended = self.ledger.finalize("mission ended" + why)
        self._save(finished=True)
        actions: list[Action] = [MissionFinished(tuple(ended)), Note(
            "info", f"mission finished: {self.ledger.counts()}; {len(ended)} sensors abandoned at the end")]
        if self.unreported:
            late = sorted(self.unreported)
            actions.append(Note("warning", f"no upload report of sensors {late[:5]}{' and more' if len(late) > 5 else ''} "
                                           "within status_timeout_s: their read time and bytes are the statuses'"))
            self.unreported.clear()
        return actions

    # -- rules ----------------------------------------------------------------------------

    def route_need(self, status: Status) -> float:
        """Battery the rest of the UAV's planned route needs, less the margin."""
        uav = self.uavs[status.uav_id]
        waypoints = self.routes.get(status.uav_id, [])
        left = waypoints[status.current_waypoint:] if status.current_waypoint >= 0 else []
        need = remaining_route_need(status.x, status.y, left, (self.scenario.dock_x, self.scenario.dock_y),
                                    uav.speed_mps, uav.t0_s / 2, uav.reserve_s,
                                    hovering=status.state == VehicleState.COLLECTING)
        return need - self.settings.battery_margin_s

    def mission_over(self, now: float) -> bool:
        """Every UAV of the fleet has landed, dropped out or stays on the ground with an empty
        route, and no re-plan is under way or wanted (unless the planner is silent); a dropped
        UAV that came back must land or go silent again first; a read a status reported waits up to
        ``status_timeout_s`` for its upload report (its time and bytes)."""
        if self.asked is not None or self.ledger.plan_id < 0 or (self.replan_wanted and not self.planner_silent(now)):
            return False
        if any(now - t <= self.settings.status_timeout_s for t in self.unreported.values()):
            return False
        for uav_id in self.uavs:
            state = self.last_state.get(uav_id)
            terminal = state is not None and VehicleState(state) in TERMINAL_STATES
            if uav_id in self.dropped:
                if not terminal and now - self.seen.get(uav_id, -1e9) <= self.settings.status_timeout_s:
                    return False  # back and still flying
            elif not terminal and not (state == VehicleState.IDLE and not self.route_sensors.get(uav_id)):
                return False  # flying, or on the ground with a route still to fly
        return True

    def planner_silent(self, now: float) -> bool:
        """No planner heartbeat for ``planner_timeout_s`` (or none at all since the start)."""
        heard = self.started if self.planner_seen is None else self.planner_seen
        return now - heard > self.settings.planner_timeout_s

    def _fallback_due(self, now: float) -> bool:
        """A re-plan is needed, the planner has been silent for ``planner_timeout_s`` (or left the
        request that long unanswered) and the fallback is on and has not failed on this plan."""
        unanswered = self.asked is not None and now - self.asked > self.settings.planner_timeout_s
        return (self.settings.fallback_replan and not self.finished and self.plan is not None
                and (self.replan_wanted or self.asked is not None)
                and (self.planner_silent(now) or unanswered)
                and (self.fallback_failure is None or self.fallback_failure[0] != self.ledger.plan_id))

    def _owners(self, sensor_ids: Iterable[int]) -> dict[int, str]:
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

    def _read_by(self, uav_id: str, new: list[int], owners: dict[int, str]) -> list[Action]:
        """Sensors ``uav_id`` newly read (``owners``: the live UAV each was assigned to): re-plan
        when one is on another live UAV's route."""
        if uav_id in self.dropped:
            return self._replan_if_taken_from_others() if new else []
        taken = [sid for sid in new if owners.get(sid, uav_id) != uav_id]
        if not taken or self.finished:
            return []
        self._want_replan()  # the re-plan came while it read them: the other one need not fly there
        return [Note("warning", f"{uav_id} read sensors {taken[:5]} assigned to another UAV; re-planning")]

    def _replan_if_taken_from_others(self) -> list[Action]:
        """Re-plan when a sensor already collected is on the route of a live UAV that did not
        read it (read by a dropped UAV, or by another while the plan was being made)."""
        taken = sorted(sid for u, ids in self.route_sensors.items() if u not in self.dropped for sid in ids
                       if self.ledger.get(sid).state == SensorState.COLLECTED and self.ledger.get(sid).uav_id != u)
        if not taken or self.finished:
            return []
        self._want_replan()
        return [Note("warning", f"sensors {taken[:5]} on live routes were read by another UAV; re-planning")]

    # -- diagnostics ----------------------------------------------------------------------

    def clock(self, ns: int, now: float) -> None:
        """The simulated clock (``use_sim_time``) reads ``ns`` at wall time ``now``."""
        if self._clock is None or ns != self._clock[0]:
            self._clock = (ns, now)

    def clock_problem(self, now: float) -> str:
        """"" unless the simulated clock has run and then stood still for ``clock_timeout_s``."""
        if self._clock is None or self._clock[0] <= 0 or now - self._clock[1] <= self.settings.clock_timeout_s:
            return ""
        return f"/clock stopped at {self._clock[0] * 1e-9:.1f} s for {now - self._clock[1]:.1f} s"

    def network_sensors(self) -> list[Sensor]:
        """The scenario's sensors and those that joined, the dead ones not alive (for a plan's publication)."""
        died = set(self.died)
        return [replace(s, alive=False) if s.id in died else s for s in [*self.scenario.sensors, *self.added]]

    def health(self, now: float) -> Health:
        """The node's and each UAV link's diagnostics at ``now``."""
        problems = []
        if self.fallback_plan_id == self.ledger.plan_id >= 0 and self.planner_silent(now):
            problems.append(f"planner silent: fallback plan {self.fallback_plan_id} by the coordinator")
        elif self.planner_seen is None:
            if now - self.started > self.settings.planner_timeout_s and self.ledger.plan_id < 0:
                problems.append(f"planner not heard from in {now - self.started:.0f} s")
        elif now - self.planner_seen > self.settings.planner_timeout_s:
            problems.append(f"planner silent for {now - self.planner_seen:.1f} s")
        if self.clock_problem(now):
            problems.append(self.clock_problem(now))
        counts = self.ledger.counts()
        summary = (f"plan {self.ledger.plan_id}: {counts['collected']} collected, {counts['assigned']} assigned, "
                   f"{counts['pending']} pending, {counts['abandoned']} abandoned"
                   + ("; mission finished" if self.finished else ""))
        level = "error" if problems and self.replan_wanted else "warn" if problems else "ok"
        told = bool(problems) and level != self._level
        self._level = level
        links = tuple(self._link_health(u, now) for u in self.uavs)
        return Health(level, "; ".join(problems) or summary, counts, links,
                      Note("error" if level == "error" else "warning", "; ".join(problems)) if told else None)

    def _link_health(self, uav_id: str, now: float) -> LinkHealth:
        status, seen = self.latest.get(uav_id), self.seen.get(uav_id)
        timeout = self.settings.status_timeout_s
        if uav_id in self.dropped:
            back = " (reporting again)" if seen is not None and now - seen <= timeout else ""
            return LinkHealth(uav_id, "warn", f"dropped: {self.dropped[uav_id]}{back}")
        if status is None or seen is None:
            return LinkHealth(uav_id, "warn", f"no status yet ({now - self.started:.0f} s)")
        rate, gap = self.links.quality(uav_id, now)
        degraded = gap > timeout / 2
        return LinkHealth(uav_id, "warn" if degraded or status.note else "ok",
                          f"{status.state.name}, battery {status.battery_s:.0f} s, status {now - seen:.1f} s ago, "
                          f"{rate:.1f}/s" + (f": link degraded, statuses {gap:.1f} s apart" if degraded else "")
                          + (f"; {status.note}" if status.note else ""),
                          {"plan_id": status.plan_id, "rate_hz": round(rate, 2), "longest_gap_s": round(gap, 2)})
