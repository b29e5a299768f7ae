"""Topic and service names, QoS profiles and message <-> core conversions shared by the nodes.

Every name is relative, resolved in the node's namespace: at the root namespace the fleet
topics are ``/fleet/...``, the per-vehicle topics ``/<uav_id>/...`` and the service
``/planner/replan``; with ``-r __ns:=/fleetA`` on every node of a fleet they all move under
``/fleetA``, so fleets share a domain without crosstalk. A UAV proxy may run in its own
namespace ``<fleet ns>/<uav_id>`` (then its topics are its own relative names) or in the
fleet's namespace (then ``<uav_id>/...``): either way they meet the planner's and the
coordinator's ``<fleet ns>/<uav_id>/...`` (see :func:`proxy_topic`). ``/clock`` stays
absolute, as in every ROS graph. Plans, routes, paths and the network are RELIABLE +
TRANSIENT_LOCAL so a late joiner gets the current ones; status streams are RELIABLE,
VOLATILE, depth 10.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from typing import TYPE_CHECKING, Collection, Iterable, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from uav_fleet_msgs.msg import (
    CollectionPoint as CollectionPointMsg,
    FleetPlan,
    MissionProgress,
    Route,
    RouteWaypoint,
    SensorData,
    SensorHello,
    SensorNetwork,
    SensorNode,
    SensorState as SensorStateMsg,
    UavMetrics as UavMetricsMsg,
    UavStatus,
)
from uav_fleet_msgs.srv import Replan

from ..core.inputs import StatusReading, StatusVerdict, battery_kept, check_status
from ..core.mission import monitor as mon
from ..core.mission.ledger import SensorLedger, SensorRecord
from ..core.plan import Plan
from ..core.scenario import MAX_SENSORS, Scenario, Sensor, Uav
from ..core.vehicle import FlightRoute, FlightWaypoint, VehicleState, VehicleStatus

if TYPE_CHECKING:  # sklearn (behind collection_points) costs seconds at every proxy start
    from ..backends.outcomes import Upload
    from ..core.collection_points import CollectionPoint

FRAME_ID = "map"
FLEET_PLAN = "fleet/plan"
FLEET_NETWORK = "fleet/network"
FLEET_MARKERS = "fleet/markers"
FLEET_PROGRESS = "fleet/progress"
FLEET_SENSOR_UPDATES = "fleet/sensor_updates"
FLEET_CAMPAIGN = "fleet/campaign"
REPLAN_SERVICE = "planner/replan"

LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Subscriptions to plans and routes: TRANSIENT_LOCAL as LATCHED, but deep enough that plans of two
#: publishers arriving together (a restarted planner's latest and the coordinator's fallback) are
#: both taken, not the one overwritten by the other in a history of one.
PLANS_IN = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
STREAM = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: Sensor updates: deep enough for a burst the size of the largest network; publish with it too.
SENSOR_UPDATES = QoSProfile(depth=MAX_SENSORS, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)

#: States in which the battery is being drained by flight.
_AIRBORNE = frozenset({VehicleState.TAKING_OFF, VehicleState.EN_ROUTE, VehicleState.COLLECTING,
                       VehicleState.RETURNING})
_UINT32_MAX = 2**32 - 1


def uav_topic(uav_id: str, name: str) -> str:
    """``<uav_id>/<name>`` relative to the fleet's namespace, e.g. ``uav_1/status``."""
    return f"{uav_id}/{name}"


def proxy_topic(namespace: str, uav_id: str, name: str) -> str:
    """A UAV proxy's topic: ``name`` when the proxy runs in its own ``.../<uav_id>`` namespace,
    else ``<uav_id>/<name>``; both resolve to ``<fleet ns>/<uav_id>/<name>``."""
    return name if namespace.rstrip("/").rsplit("/", 1)[-1] == uav_id else uav_topic(uav_id, name)


def fleet_topic_of_proxy(namespace: str, uav_id: str, name: str) -> str:
    """A fleet topic (``fleet/...``) as a UAV proxy in ``namespace`` names it: absolute in the
    fleet's namespace, the parent of the proxy's own ``.../<uav_id>`` namespace if it has one."""
    ns = namespace.rstrip("/")
    fleet = ns.rsplit("/", 1)[0] if ns.rsplit("/", 1)[-1] == uav_id else ns
    return f"{fleet}/{name}"


def header(stamp: Time, frame_id: str = FRAME_ID) -> Header:
    """A header in the scenario's local ENU frame."""
    return Header(stamp=stamp, frame_id=frame_id)


def point(x: float, y: float, z: float = 0.0) -> Point:
    return Point(x=float(x), y=float(y), z=float(z))


def pose(x: float, y: float, z: float = 0.0) -> Pose:
    """A pose at (x, y, z), level and facing east."""
    return Pose(position=point(x, y, z), orientation=Quaternion(w=1.0))


def stamp_of(t: float) -> Time:
    """A builtin_interfaces/Time of ``t`` seconds (clamped at 0)."""
    ns = max(0, int(round(t * 1e9)))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_s(msg) -> float:
    """A message's header stamp in seconds."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def route_msgs(scenario: Scenario, plan: Plan, stamp: Time) -> dict[str, Route]:
    """One Route per UAV of the plan (dead UAVs get an empty route)."""
    altitude = {u.id: u.altitude_m for u in scenario.uavs}
    dock_lat, dock_lon = scenario.to_geodetic(scenario.dock_x, scenario.dock_y)
    routes = {}
    for u in plan.uavs:
        z = altitude.get(u.uav_id, 30.0)
        waypoints = [
            RouteWaypoint(
                cp_id=int(s.cp_id), position=point(s.x, s.y, z), latitude=float(s.lat),
                longitude=float(s.lon), altitude=float(z), sensor_ids=[int(i) for i in s.sensor_ids],
                arrival_s=float(s.arrival_s), departure_s=float(s.departure_s),
            )
            for s in (u.stops if u.alive else [])
        ]
        routes[u.uav_id] = Route(
            header=header(stamp), uav_id=u.uav_id, plan_id=int(plan.plan_id),
            start=point(u.start_x, u.start_y), dock=point(u.dock_x, u.dock_y),
            dock_latitude=float(dock_lat), dock_longitude=float(dock_lon), waypoints=waypoints,
            planned_duration_s=float(u.duration_s if u.alive else 0.0),
            planned_distance_m=float(u.distance_m if u.alive else 0.0),
        )
    return routes


def fleet_plan_msg(scenario: Scenario, plan: Plan, stamp: Time, routes: dict[str, Route] | None = None) -> FleetPlan:
    """The FleetPlan message of ``plan`` (routes, abandoned sensors with reasons, Table 1);
    ``routes``: its :func:`route_msgs`, when already made."""
    metrics = plan.metrics or {}
    abandoned = sorted(plan.abandoned.items())
    return FleetPlan(
        header=header(stamp), plan_id=int(plan.plan_id), scenario_name=plan.scenario_name,
        mode=plan.mode, algorithm=plan.algorithm, seed=int(plan.seed),
        routes=list((route_msgs(scenario, plan, stamp) if routes is None else routes).values()),
        abandoned_sensor_ids=[int(i) for i, _ in abandoned],
        abandoned_reasons=[str(r) for _, r in abandoned],
        dead_uav_ids=[u.uav_id for u in plan.uavs if not u.alive],
        collected_sensor_ids=[int(i) for i in plan.collected],
        metrics=[
            UavMetricsMsg(
                uav_id=m["uav_id"], operation_cost=float(m["operation_cost"]),
                operation_duration_s=float(m["operation_duration_s"]),
                time_difference_s=float(m["time_difference_s"]), visited_sensors=int(m["visited_sensors"]),
                travelled_distance_m=float(m["travelled_distance_m"]),
                time_violation_s=float(m["time_violation_s"]),
                collected_priority=float(m.get("collected_priority", 0.0)),
            )
            for m in metrics.get("uavs", [])
        ],
        collected_priority=float(metrics.get("collected_priority", 0.0)),
        collected_priority_share=_share(metrics),
    )


def _share(metrics: dict) -> float:
    total = float(metrics.get("total_priority", 0.0))
    return float(metrics.get("collected_priority", 0.0)) / total if total > 0 else 0.0


def path_msg(route: Route) -> Path:
    """The route as a nav_msgs/Path: start, the collection points, the dock."""
    z = route.waypoints[0].position.z if route.waypoints else 0.0
    points = [route.start] + [w.position for w in route.waypoints] + [route.dock]
    poses = [
        PoseStamped(header=route.header, pose=pose(p.x, p.y, z))
        for p in points
    ]
    return Path(header=route.header, poses=poses)


@functools.lru_cache(maxsize=2 * MAX_SENSORS)
def _sensor_node(s: Sensor, lat: float, lon: float) -> SensorNode:
    """The SensorNode of a sensor at (lat, lon); sensors are frozen, so it is made once per value
    and reused by every plan's network (5,000 sensors took a tenth of a second each time)."""
    return SensorNode(
        id=int(s.id), position=point(s.x, s.y), latitude=float(lat), longitude=float(lon),
        data_priority=float(s.data_priority), priority=float(s.rho), read_cycle_s=float(s.read_cycle_s),
        residual_energy=float(s.residual_energy), buffer_fill=float(s.buffer_fill),
        data_bytes=int(s.data_bytes), alive=bool(s.alive),
    )


def network_msg(scenario: Scenario, cps: list[CollectionPoint], stamp: Time,
                sensors: Sequence[Sensor] | None = None) -> SensorNetwork:
    """The sensor network (``sensors``, default the scenario's) and its collection points."""
    sensors = scenario.sensors if sensors is None else sensors
    nodes = [_sensor_node(s, lat, lon)
             for s, (lat, lon) in zip(sensors, scenario.to_geodetic_many([(s.x, s.y) for s in sensors]))]
    points = []
    for c, (lat, lon) in zip(cps, scenario.to_geodetic_many([(c.x, c.y) for c in cps])):
        points.append(CollectionPointMsg(
            id=int(c.id), position=point(c.x, c.y), latitude=float(lat), longitude=float(lon),
            sensor_ids=[int(i) for i in c.sensor_ids], hover_s=float(c.hover_s), priority=float(c.priority),
        ))
    return SensorNetwork(
        header=header(stamp), scenario_name=scenario.name, origin_latitude=scenario.origin_lat,
        origin_longitude=scenario.origin_lon, origin_altitude=scenario.origin_alt,
        link_range_m=float(scenario.link_range_m), sensors=nodes, collection_points=points,
    )


_PALETTE = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
            (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5)]


def markers_msg(scenario: Scenario, plan: Plan, routes: dict[str, Route], stamp: Time) -> MarkerArray:
    """RViz markers: sensors (green alive, grey dead, red abandoned), dock, the geofence and the
    no-fly zones (:func:`airspace_markers`), one line strip per route."""
    h = header(stamp)
    sensors = Marker(header=h, ns="sensors", id=0, type=Marker.SPHERE_LIST, action=Marker.ADD)
    sensors.scale.x = sensors.scale.y = sensors.scale.z = 25.0
    sensors.pose.orientation.w = 1.0
    grey, red, green = (ColorRGBA(r=r, g=g, b=b, a=1.0)
                        for r, g, b in ((0.5, 0.5, 0.5), (0.9, 0.1, 0.1), (0.1, 0.7, 0.2)))  # dead, abandoned, planned
    sensors.points = [point(s.x, s.y) for s in scenario.sensors]
    sensors.colors = [grey if not s.alive else red if s.id in plan.abandoned else green for s in scenario.sensors]
    dock = Marker(header=h, ns="dock", id=0, type=Marker.CUBE, action=Marker.ADD)
    dock.pose.position = point(scenario.dock_x, scenario.dock_y)
    dock.pose.orientation.w = 1.0
    dock.scale.x = dock.scale.y = dock.scale.z = 60.0
    dock.color = ColorRGBA(r=0.0, g=0.0, b=0.0, a=1.0)
    markers = [sensors, dock, *airspace_markers(scenario, h)]
    for i, route in enumerate(routes.values()):
        line = Marker(header=h, ns="routes", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
        line.pose.orientation.w = 1.0
        line.scale.x = 8.0
        r, g, b = _PALETTE[i % len(_PALETTE)]
        line.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
        line.points = [route.start] + [w.position for w in route.waypoints] + [route.dock]
        line.text = route.uav_id
        markers.append(line)
    return MarkerArray(markers=markers)


def airspace_markers(scenario: Scenario, h: Header) -> list[Marker]:
    """A closed line strip per outline: the geofence (ns ``geofence``, green) and each no-fly zone
    (ns ``no_fly``, red, id = its index in the scenario)."""
    out = []
    zone = 0
    for kind, ring in scenario.airspace.outlines():
        m = Marker(header=h, ns=kind, id=zone if kind == "no_fly" else 0, type=Marker.LINE_STRIP, action=Marker.ADD)
        zone += kind == "no_fly"
        m.pose.orientation.w = 1.0
        m.scale.x = 4.0
        m.color = ColorRGBA(r=0.1, g=0.6, b=0.2, a=1.0) if kind == "geofence" else ColorRGBA(r=0.85, g=0.1, b=0.1, a=1.0)
        m.points = [point(x, y) for x, y in [*ring, ring[0]]]
        out.append(m)
    return out


def sensor_from_msg(msg: SensorNode) -> Sensor:
    """The core Sensor of a SensorNode message (an ADDED update); raises ValueError naming the
    field out of range. A field left 0 that means "not given" takes the Sensor default:
    ``data_priority``, ``read_cycle_s`` and ``residual_energy`` (as senders leave them), and
    ``priority`` (0: derived from the inputs)."""
    return Sensor(
        id=int(msg.id), x=float(msg.position.x), y=float(msg.position.y),
        data_priority=float(msg.data_priority) or Sensor.data_priority,
        read_cycle_s=float(msg.read_cycle_s) or Sensor.read_cycle_s,
        residual_energy=float(msg.residual_energy) or Sensor.residual_energy,
        buffer_fill=float(msg.buffer_fill), priority=float(msg.priority) if msg.priority != 0 else None,
    )


def network_changes(msg: SensorNetwork, known: set[int]) -> tuple[list[Sensor], list[int], list[str]]:
    """What a SensorNetwork says beside the ``known`` sensors: the sensors it adds (as alive as it
    says), the known ones dead, and why a sensor it adds cannot be read (that one left out)."""
    added, problems = [], []
    for s in (s for s in msg.sensors if s.id not in known):
        try:
            added.append(dataclasses.replace(sensor_from_msg(s), alive=bool(s.alive)))
        except ValueError as e:
            problems.append(f"ignoring sensor {s.id}: {e}")
    return added, sorted(int(s.id) for s in msg.sensors if s.id in known and not s.alive), problems


def flight_route(msg: Route, altitude_m: float | None = None) -> FlightRoute:
    """The backend's FlightRoute from a Route message; raises ValueError on a malformed one."""
    if not msg.uav_id:
        raise ValueError("route has no uav_id")
    waypoints = []
    for i, w in enumerate(msg.waypoints):
        values = (w.position.x, w.position.y, w.latitude, w.longitude, w.departure_s - w.arrival_s)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"route {msg.uav_id} plan {msg.plan_id}: waypoint {i} has a non-finite value")
        if w.departure_s < w.arrival_s:
            raise ValueError(f"route {msg.uav_id} plan {msg.plan_id}: waypoint {i} departs before it arrives")
        waypoints.append(FlightWaypoint(
            cp_id=int(w.cp_id), x=float(w.position.x), y=float(w.position.y), lat=float(w.latitude),
            lon=float(w.longitude), hover_s=float(w.departure_s - w.arrival_s),
            sensor_ids=tuple(int(s) for s in w.sensor_ids),
        ))
    if not all(math.isfinite(v) for v in (msg.dock.x, msg.dock.y, msg.dock_latitude, msg.dock_longitude)):
        raise ValueError(f"route {msg.uav_id} plan {msg.plan_id}: dock has a non-finite value")
    alt = altitude_m if altitude_m is not None else (msg.waypoints[0].altitude if msg.waypoints else 30.0)
    return FlightRoute(
        uav_id=msg.uav_id, plan_id=int(msg.plan_id), waypoints=tuple(waypoints), dock_x=float(msg.dock.x),
        dock_y=float(msg.dock.y), dock_lat=float(msg.dock_latitude), dock_lon=float(msg.dock_longitude),
        altitude_m=float(alt),
    )


def status_msg(status: VehicleStatus, plan_id: int, stamp: Time) -> UavStatus:
    """The UavStatus message of a backend status."""
    missed = sorted(status.missed.items())
    return UavStatus(
        header=header(stamp), uav_id=status.uav_id, plan_id=int(plan_id), state=int(status.state),
        pose=pose(status.x, status.y, status.z),
        latitude=_finite(status.lat), longitude=_finite(status.lon), battery_s=float(status.battery_s),
        battery_pct=float(status.battery_pct), current_waypoint=int(status.current_waypoint),
        sensors_collected=[int(i) for i in status.collected],
        sensors_missed=[int(i) for i, _ in missed], missed_reasons=[str(r) for _, r in missed],
        detail=status.detail,
    )


def _finite(v: float) -> float:
    return float(v) if math.isfinite(v) else 0.0


def status_reading(msg: UavStatus) -> StatusReading:
    """The fields of a UavStatus that :func:`.core.inputs.check_status` looks at."""
    p = msg.pose.position
    return StatusReading(uav_id=msg.uav_id, state=int(msg.state), x=p.x, y=p.y, z=p.z, battery_s=msg.battery_s,
                         sensors_collected=tuple(int(i) for i in msg.sensors_collected),
                         sensors_missed=tuple(int(i) for i in msg.sensors_missed),
                         missed_reasons=tuple(msg.missed_reasons))


def checked_status(msg: UavStatus, uav: Uav, previous: UavStatus | None = None,
                   known_sensors: Collection[int] | None = None) -> tuple[UavStatus | None, StatusVerdict]:
    """The status to use of ``msg`` received on ``uav``'s topic (None when the whole of it is
    refused) and the verdict (:func:`.core.inputs.check_status`). A field that cannot be true
    is taken from ``previous`` (the latest status used; else the UAV's start, or for the
    battery its endurance); a battery above the endurance is planned as the endurance; sensor
    ids not in ``known_sensors`` are left out."""
    verdict = check_status(status_reading(msg), uav.id, uav.endurance_s, known_sensors)
    if verdict.refused:
        return None, verdict
    if not (verdict.problems or verdict.capped):
        return msg, verdict
    out = copy.deepcopy(msg)
    if not verdict.position_ok:
        out.pose = copy.deepcopy(previous.pose) if previous is not None else pose(uav.start_x, uav.start_y)
    if verdict.battery_s is not None:
        out.battery_s = verdict.battery_s
    else:
        airborne = VehicleState(msg.state) not in (VehicleState.IDLE, VehicleState.LANDED)
        out.battery_s = battery_kept(None if previous is None else previous.battery_s,
                                     stamp_s(previous) if previous is not None else 0.0, stamp_s(msg), airborne,
                                     uav.endurance_s)
    unknown = set(verdict.unknown_sensors)
    out.sensors_collected = [i for i in msg.sensors_collected if i not in unknown]
    missed = list(zip(msg.sensors_missed, msg.missed_reasons)) if verdict.missed_ok else []
    out.sensors_missed = [i for i, _ in missed if i not in unknown]
    out.missed_reasons = [r for i, r in missed if i not in unknown]
    return out, verdict


def battery_msg(status: VehicleStatus, stamp: Time, frame_id: str) -> BatteryState:
    """sensor_msgs/BatteryState of a status: percentage 0..1, unmeasured quantities NaN."""
    nan = math.nan
    pct = status.battery_pct / 100.0 if math.isfinite(status.battery_pct) else nan
    return BatteryState(
        header=header(stamp, frame_id), voltage=nan, temperature=nan, current=nan, charge=nan,
        capacity=nan, design_capacity=nan, percentage=min(1.0, max(0.0, pct)) if math.isfinite(pct) else nan,
        power_supply_status=(BatteryState.POWER_SUPPLY_STATUS_DISCHARGING if status.state in _AIRBORNE
                             else BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING),
        power_supply_health=BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN,
        power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN, present=True,
    )


def upload_msgs(uav_id: str, up: Upload, cp_id: int) -> tuple[SensorHello, SensorData]:
    """The SensorHello (stamped when the upload began) and SensorData of one upload outcome."""
    hello = SensorHello(header=header(stamp_of(up.t - up.upload_s)), uav_id=uav_id, sensor_id=up.sensor_id,
                        cp_id=cp_id)
    data = SensorData(header=header(stamp_of(up.t)), uav_id=uav_id, sensor_id=up.sensor_id, ok=bool(up.ok),
                      data_bytes=min(_UINT32_MAX, max(0, int(round(up.data_bytes)))), upload_s=float(up.upload_s),
                      reason=up.reason)
    return hello, data


def monitor_status(msg: UavStatus, verdict: StatusVerdict) -> mon.Status:
    """The monitor's :class:`~.core.mission.monitor.Status` of a UavStatus the input checks passed."""
    return mon.Status(msg.uav_id, msg.state, msg.plan_id, stamp_s(msg), msg.pose.position.x, msg.pose.position.y,
                      msg.battery_s, msg.current_waypoint, tuple(msg.sensors_collected),
                      tuple(zip(msg.sensors_missed, msg.missed_reasons)), msg.detail, tuple(verdict.problems),
                      verdict.capped or "")


def replan_request(ask: mon.RequestReplan, statuses: Iterable[UavStatus]) -> Replan.Request:
    """The planner/replan request of a monitor's :class:`~.core.mission.monitor.RequestReplan`,
    with the latest ``statuses`` of the UAVs still in the mission."""
    return Replan.Request(dropped_uav_ids=list(ask.dropped), collected_sensor_ids=list(ask.collected),
                          uav_states=list(statuses), reason=ask.reason)


@functools.lru_cache(maxsize=2 * MAX_SENSORS)
def _sensor_row(r: SensorRecord) -> SensorStateMsg:
    """The published row of a ledger record; records are frozen, so one message per value is made
    once and reused (the coordinator publishes every row several times a second: 5,000 rows
    took 0.1 s to build each time)."""
    return SensorStateMsg(sensor_id=r.sensor_id, state=int(r.state), uav_id=r.uav_id, reason=r.reason or r.note,
                          read_s=r.time, data_bytes=r.data_bytes)


def progress_msg(ledger: SensorLedger, uav_ids: Iterable[str], dropped: Iterable[str], finished: bool,
                 stamp: Time) -> MissionProgress:
    """The MissionProgress of a ledger: its counts and rows, the UAVs (``uav_ids``) still active and
    those ``dropped``."""
    counts = ledger.counts()
    rows = [_sensor_row(r) for r in ledger.as_rows()]
    dropped = set(dropped)
    return MissionProgress(
        header=header(stamp), plan_id=max(ledger.plan_id, 0), total=len(rows), pending=counts["pending"],
        assigned=counts["assigned"], collected=counts["collected"], abandoned=counts["abandoned"],
        active_uavs=[u for u in uav_ids if u not in dropped], dropped_uavs=sorted(dropped), sensors=rows,
        finished=finished)
