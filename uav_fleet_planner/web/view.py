"""The operator page's state, built from the fleet's messages (ROS-free: messages are read by attribute).

:class:`FleetView` keeps what the page draws: the map (scenario bounds, dock, starts, the
operator actions the page offers and whether they need a token), sensors with their mission
state, collection points, each UAV's planned route, flown track, position, state and battery,
the mission progress and a list of events. :meth:`FleetView.snapshot` gives all of it as a
JSON-ready dict (sent to a page when it connects); :meth:`FleetView.delta` gives what changed
since the previous call (sent to every page), so a reload or a late page always starts from the
whole current state.

A frame is ``{"type": "snapshot" | "delta", "seq": n, ...parts}``; in a delta, ``sensors`` and
``uavs`` hold only the changed entries (merged by id), ``tracks`` and ``events`` only the new
points and events (appended), the other parts replace the page's.
"""

from __future__ import annotations

import math
import time
from typing import Any, Iterable

from ..core.colours import uav_colours
from ..core.mission.ledger import SensorState
from ..core.scenario import Scenario
from ..core.vehicle import VehicleState
from .actions import Action

#: A flown track gets a point when the UAV has moved this far (m) or changed state.
TRACK_STEP_M = 5.0
#: Longest track kept per UAV; beyond it every other point is dropped.
TRACK_MAX_POINTS = 4000
#: Events kept (the oldest go first).
EVENTS_MAX = 200
#: The same log line from the same node is shown again only after this long (s).
REPEAT_S = 30.0
#: Diagnostic levels (``diagnostic_msgs/DiagnosticStatus``) and log severities (``rcl_interfaces/Log``).
DIAG_LEVELS = {1: "warn", 2: "error", 3: "error"}
LOG_WARN = 30


def _r(v: float) -> float:
    return round(float(v), 1)


def _stamp_s(msg: Any) -> float | None:
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None:
        return None
    t = stamp.sec + stamp.nanosec * 1e-9
    return t if t > 0 else None


class FleetView:
    """Everything the operator page shows; fed message by message, read as snapshot or delta."""

    def __init__(self, scenario: Scenario, actions: Iterable[Action] = (), token_required: bool = False,
                 wall_stamps: bool = False) -> None:
        """``wall_stamps``: the fleet stamps its messages with the wall clock (no simulated clock);
        mission time then counts from the first stamp the page receives."""
        self.map = {
            "name": scenario.name, "x_min": scenario.x_min, "x_max": scenario.x_max, "y_min": scenario.y_min,
            "y_max": scenario.y_max, "dock": [scenario.dock_x, scenario.dock_y],
            "starts": {u.id: [u.start_x, u.start_y] for u in scenario.uavs}, "uav_ids": [u.id for u in scenario.uavs],
            "colours": uav_colours([u.id for u in scenario.uavs]),
            "origin": [scenario.origin_lat, scenario.origin_lon],
            "airspace": [{"kind": kind, "ring": [[_r(x), _r(y)] for x, y in ring]}
                         for kind, ring in scenario.airspace.outlines()],
            "actions": [a.page() for a in actions], "token_required": token_required,
        }
        self.sensors: dict[int, dict] = {
            s.id: {"id": s.id, "x": _r(s.x), "y": _r(s.y), "p": _r(s.rho), "s": "pending", "u": "", "r": "",
                   "alive": s.alive}
            for s in scenario.sensors
        }
        self.cps: list[dict] = []
        self.routes: dict[str, dict] = {}
        self.uavs: dict[str, dict] = {}
        self.tracks: dict[str, list[list[float]]] = {u.id: [] for u in scenario.uavs}
        self.events: list[dict] = []
        self.campaign: dict | None = None
        self.server: dict = {"dropped_frames": 0, "clients": 0}
        self.progress: dict = {
            "plan_id": None, "plans": 0, "total": len(self.sensors), "pending": len(self.sensors), "assigned": 0,
            "collected": 0, "abandoned": 0, "collected_priority": 0.0, "planned_priority": 0.0,
            "total_priority": _r(sum(s["p"] for s in self.sensors.values() if s["alive"])), "finished": False,
            "dropped": [], "replan_t": None, "replan_wall": None, "replan_latency_s": None,
        }
        self.seq = 0
        self._dirty: set[str] = set()
        self._dirty_sensors: set[int] = set()
        self._dirty_uavs: set[str] = set()
        self._new_points: dict[str, list[list[float]]] = {}
        self._new_events: list[dict] = []
        self._trigger_wall: float | None = None
        self._mission_t: float | None = None  # the latest mission time a message carried (s)
        self._origin: float | None = None if wall_stamps else 0.0  # the stamp of mission time 0
        self._said: dict[tuple[str, str], float] = {}
        self._diag_levels: dict[str, int] = {}

    # -- inputs -------------------------------------------------------------------------------

    def on_network(self, msg: Any) -> None:
        """``SensorNetwork``: sensor positions and priorities, collection points."""
        for s in msg.sensors:
            row = self.sensors.setdefault(int(s.id), {"id": int(s.id), "s": "pending", "u": "", "r": ""})
            row.update(x=_r(s.position.x), y=_r(s.position.y), p=_r(s.priority), alive=bool(s.alive))
            self._dirty_sensors.add(int(s.id))
        self.cps = [{"id": int(c.id), "x": _r(c.position.x), "y": _r(c.position.y), "n": len(c.sensor_ids)}
                    for c in msg.collection_points]
        self.progress["total_priority"] = _r(sum(s.get("p", 0.0) for s in self.sensors.values() if s.get("alive")))
        self._dirty |= {"cps", "progress"}

    def on_plan(self, msg: Any, wall: float | None = None) -> None:
        """``FleetPlan``: routes, assignments, abandoned sensors; a new plan id is a (re-)plan event."""
        wall = time.time() if wall is None else wall
        previous = self.progress["plan_id"]
        plan_id = int(msg.plan_id)
        if previous == plan_id:
            return  # re-delivered after a restart: nothing new
        for route in msg.routes:
            self.on_route(route)
        assigned = {int(s): r.uav_id for r in msg.routes for w in r.waypoints for s in w.sensor_ids}
        abandoned = dict(zip((int(i) for i in msg.abandoned_sensor_ids), msg.abandoned_reasons))
        for sid, row in self.sensors.items():
            if row["s"] == "collected":
                continue
            new = (("assigned", assigned[sid], "") if sid in assigned else
                   ("abandoned", "", abandoned[sid]) if sid in abandoned else ("pending", "", ""))
            if (row["s"], row["u"], row["r"]) != new:
                row["s"], row["u"], row["r"] = new
                self._dirty_sensors.add(sid)
        p = self.progress
        p.update(plan_id=plan_id, plans=p["plans"] + 1, planned_priority=_r(msg.collected_priority))
        alive = sum(1 for r in msg.routes if r.waypoints)
        text = f"plan {plan_id}: {len(assigned)} sensors on {alive} UAVs, {len(abandoned)} abandoned"
        if previous is None:
            self.event("plan", "info", text, self._time(msg), wall)
        else:
            latency = wall - self._trigger_wall if self._trigger_wall is not None else None
            p.update(replan_t=self._time(msg), replan_wall=wall,
                     replan_latency_s=round(latency, 3) if latency is not None else None)
            if plan_id < previous:
                self.event("plan", "warn", f"plan id went back ({previous} -> {plan_id}): planner restarted; {text}",
                           self._time(msg), wall)
            else:
                after = f" ({latency:.2f} s after the drop-out)" if latency is not None else ""
                self.event("replan", "info", f"re-plan -> {text}{after}", self._time(msg), wall)
        self._trigger_wall = None
        self._dirty.add("progress")

    def on_route(self, msg: Any) -> None:
        """``Route``: one UAV's planned path, start -> collection points -> dock (the latest plan's)."""
        old = self.routes.get(msg.uav_id)
        if old is not None and old["plan_id"] > int(msg.plan_id) and self.progress["plan_id"] != int(msg.plan_id):
            return
        pts = [[_r(msg.start.x), _r(msg.start.y)]] if msg.waypoints else []
        pts += [[_r(w.position.x), _r(w.position.y)] for w in msg.waypoints]
        if msg.waypoints:
            pts.append([_r(msg.dock.x), _r(msg.dock.y)])
        route = {"plan_id": int(msg.plan_id), "pts": pts}
        if route != old:
            self.routes[msg.uav_id] = route
            self._dirty.add("routes")

    def on_progress(self, msg: Any, wall: float | None = None) -> None:
        """``MissionProgress``: every sensor's state; new drop-outs are events."""
        wall = time.time() if wall is None else wall
        for row in msg.sensors:
            sid = int(row.sensor_id)
            try:
                state = SensorState(row.state).name.lower()
            except ValueError:
                continue
            new = (state, row.uav_id, row.reason if state == "abandoned" else "")
            entry = self.sensors.get(sid)
            if entry is not None and (entry["s"], entry["u"], entry["r"]) != new:
                entry["s"], entry["u"], entry["r"] = new
                self._dirty_sensors.add(sid)
        p = self.progress
        for uav_id in msg.dropped_uavs:
            if uav_id not in p["dropped"]:
                status = self.uavs.get(uav_id, {})
                why = f": {status['state']}" + (f" ({status['detail']})" if status.get("detail") else "") \
                    if status else ""
                self.event("dropout", "error", f"{uav_id} dropped out{why}; its sensors go to a re-plan",
                           self._time(msg), wall)
                if self._trigger_wall is None:
                    self._trigger_wall = wall
        collected = sum(s.get("p", 0.0) for s in self.sensors.values() if s["s"] == "collected")
        p.update(total=int(msg.total), pending=int(msg.pending), assigned=int(msg.assigned),
                 collected=int(msg.collected), abandoned=int(msg.abandoned), finished=bool(msg.finished),
                 dropped=sorted(msg.dropped_uavs), collected_priority=_r(collected))
        if msg.finished and not self._said.get(("mission", "finished")):
            self._said[("mission", "finished")] = wall
            self.event("mission", "info", f"mission finished: {msg.collected} collected, {msg.abandoned} abandoned",
                       self._time(msg), wall)
        self._dirty.add("progress")

    def on_status(self, msg: Any, wall: float | None = None) -> None:
        """``UavStatus``: position, state, battery; the flown track grows; FAILED/LOST/LANDED are events."""
        wall = time.time() if wall is None else wall
        if not msg.uav_id:
            return
        x, y = float(msg.pose.position.x), float(msg.pose.position.y)
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        try:
            state = VehicleState(msg.state).name
        except ValueError:
            return
        old = self.uavs.get(msg.uav_id)
        battery = old["battery"] if old and old.get("battery") is not None else _r(msg.battery_pct)
        entry = {"x": _r(x), "y": _r(y), "state": state, "battery": battery, "plan_id": int(msg.plan_id),
                 "detail": msg.detail, "wp": int(msg.current_waypoint),
                 "collected": len(msg.sensors_collected), "t": self._time(msg)}
        if old is None or old["state"] != state:
            if state in ("FAILED", "LOST"):
                self.event("failure", "error", f"{msg.uav_id} {state}" + (f": {msg.detail}" if msg.detail else ""),
                           entry["t"], wall)
                if self._trigger_wall is None:
                    self._trigger_wall = wall
            elif state == "LANDED" and old is not None:
                self.event("landed", "info", f"{msg.uav_id} landed at the dock, battery {battery:.0f} %", entry["t"],
                           wall)
        self.uavs[msg.uav_id] = entry
        self._dirty_uavs.add(msg.uav_id)
        track = self.tracks.setdefault(msg.uav_id, [])
        if state == "IDLE":
            return
        if not track or math.hypot(x - track[-1][0], y - track[-1][1]) >= TRACK_STEP_M or \
                (old is not None and old["state"] != state):
            pt = [_r(x), _r(y)]
            track.append(pt)
            self._new_points.setdefault(msg.uav_id, []).append(pt)
            if len(track) > TRACK_MAX_POINTS:
                self.tracks[msg.uav_id] = track[::2]
                self._dirty.add("tracks")  # the page gets the whole thinned track

    def on_battery(self, uav_id: str, fraction: float) -> None:
        """``BatteryState.percentage`` (0..1) of ``uav_id``."""
        if not math.isfinite(fraction):
            return
        entry = self.uavs.setdefault(uav_id, {"x": None, "y": None, "state": "IDLE", "plan_id": None, "detail": "",
                                              "wp": -1, "collected": 0, "t": None})
        pct = _r(100.0 * fraction)
        if entry.get("battery") != pct:
            entry["battery"] = pct
            self._dirty_uavs.add(uav_id)

    def on_diagnostics(self, msg: Any, wall: float | None = None) -> None:
        """``DiagnosticArray``: a status that turns WARN or worse (from a lower level) becomes an event."""
        wall = time.time() if wall is None else wall
        for status in msg.status:
            raw = int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)
            before = self._diag_levels.get(status.name, 0)
            self._diag_levels[status.name] = raw
            level = DIAG_LEVELS.get(raw)
            if level and raw != before:
                self.event("diagnostic", level, f"{status.name}: {status.message}", None, wall)

    def on_log(self, msg: Any, wall: float | None = None) -> None:
        """``rcl_interfaces/Log`` from ``/rosout`` at WARN or worse (refusals, ignored input) is an event."""
        if int(msg.level) >= LOG_WARN:  # stamped by the system clock: shown at the latest mission time
            self.note("log", "error" if int(msg.level) > LOG_WARN else "warn", msg.name, msg.msg, None, wall)

    def on_campaign(self, fields: dict) -> None:
        """The latest ``fleet/campaign`` message as a flat field -> value dict."""
        if fields != self.campaign:
            self.campaign = fields
            self._dirty.add("campaign")

    def set_server(self, dropped_frames: int, clients: int) -> None:
        """The web server's own figures (frames dropped for slow pages, pages connected)."""
        new = {"dropped_frames": int(dropped_frames), "clients": int(clients)}
        if new != self.server:
            self.server = new
            self._dirty.add("server")

    # -- events -------------------------------------------------------------------------------

    @property
    def mission_t(self) -> float | None:
        """The latest mission time a message carried (s), None before any."""
        return self._mission_t

    def _time(self, msg: Any) -> float | None:
        """The mission time of a plan, progress or status message (its stamp, from the origin), kept
        as the latest."""
        t = _stamp_s(msg)
        if t is not None:
            if self._origin is None:
                self._origin = t
            t = max(t - self._origin, 0.0)
        if t is not None and (self._mission_t is None or t > self._mission_t):
            self._mission_t = t
        return t

    def event(self, kind: str, level: str, text: str, t: float | None = None, wall: float | None = None) -> None:
        """Add an event (``t``: mission time of the message, s; ``wall``: epoch s). An event without
        a mission time of its own (a ``/rosout`` line) gets the latest one seen, 0 before any, so
        every event is shown in mission time."""
        t = self._mission_t if t is None else t
        e = {"kind": kind, "level": level, "text": text, "t": round(t, 1) if t is not None else 0.0,
             "wall": round(time.time() if wall is None else wall, 3)}
        self.events.append(e)
        del self.events[:-EVENTS_MAX]
        self._new_events.append(e)

    def note(self, kind: str, level: str, source: str, text: str, t: float | None, wall: float | None) -> None:
        """An event from a log line, unless the same text came from ``source`` lately."""
        wall = time.time() if wall is None else wall
        key = (source, text)
        if wall - self._said.get(key, -math.inf) < REPEAT_S:
            return
        self._said[key] = wall
        self.event(kind, level, f"{source}: {text}", t, wall)

    # -- output -------------------------------------------------------------------------------

    def snapshot(self) -> dict:
        """The whole state, as the first frame of a page."""
        return {"type": "snapshot", "seq": self.seq, "map": self.map, "sensors": list(self.sensors.values()),
                "cps": self.cps, "routes": self.routes, "uavs": self.uavs, "tracks": self.tracks,
                "events": self.events, "progress": self.progress, "campaign": self.campaign, "server": self.server}

    def delta(self) -> dict | None:
        """What changed since the previous call, or None when nothing did."""
        if not (self._dirty or self._dirty_sensors or self._dirty_uavs or self._new_points or self._new_events):
            return None
        self.seq += 1
        frame: dict = {"type": "delta", "seq": self.seq}
        if self._dirty_sensors:
            frame["sensors"] = [self.sensors[i] for i in sorted(self._dirty_sensors) if i in self.sensors]
        if self._dirty_uavs:
            frame["uavs"] = {u: self.uavs[u] for u in sorted(self._dirty_uavs)}
        if "tracks" in self._dirty:
            frame["tracks"] = self.tracks
            frame["tracks_replace"] = True
        elif self._new_points:
            frame["tracks"] = self._new_points
        if self._new_events:
            frame["events"] = self._new_events
        for part in ("cps", "routes", "progress", "campaign", "server"):
            if part in self._dirty:
                frame[part] = getattr(self, part)
        self._dirty, self._dirty_sensors, self._dirty_uavs = set(), set(), set()
        self._new_points, self._new_events = {}, []
        return frame


def flatten(fields: Iterable[tuple[str, Any]], prefix: str = "") -> dict:
    """A message's ``(name, value)`` pairs as one flat dict of printable values (nested names dotted)."""
    out: dict = {}
    for name, value in fields:
        key = f"{prefix}{name}"
        if hasattr(value, "get_fields_and_field_types"):
            out.update(flatten(((n, getattr(value, n)) for n in value.get_fields_and_field_types()), f"{key}."))
        elif isinstance(value, (str, bool, int)):
            out[key] = value
        elif isinstance(value, float):
            out[key] = round(value, 3) if math.isfinite(value) else str(value)
        else:
            items = list(value) if hasattr(value, "__len__") else [value]
            out[key] = ", ".join(str(v) for v in items[:20]) + (f" (+{len(items) - 20})" if len(items) > 20 else "")
    return out
