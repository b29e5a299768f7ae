"""The mission scenario: map, sensor network, fleet and hover/upload model, read from YAML.

The file format is described field by field in ``config/scenarios/README.md``. Every
error in a scenario raises :class:`ScenarioError` whose message names the file and the
field path, e.g. ``scenario.yaml: sensors[3].x: not a finite number (nan)``.

Sensor priority ``rho`` in [1, 100] (the paper's impact factor) is derived from the
sensor's inputs by :func:`derived_priority` unless the sensor gives an explicit ``priority``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import attrs
import numpy as np
import pymap3d
import yaml

from .airspace import DEFAULT_MARGIN_M, Airspace, NoFlyCircle, NoFlyPolygon
from .checks import check_number as _check
from .checks import check_unique, kind
from .errors import ConfigError
from .model_reader import Invalid, ModelReader, joined

#: Weights of the derived priority (sum to 1): data priority, overdue-ness, low energy, buffer fill.
PRIORITY_WEIGHTS = {"data": 0.4, "overdue": 0.3, "energy": 0.15, "buffer": 0.15}
#: Overdue-ness ``last_read_s / read_cycle_s`` saturates at this ratio.
OVERDUE_CAP = 2.0


#: Sensor ids travel in uint32 message fields.
UINT32_MAX = 2**32 - 1
#: Largest coordinate (m) of the local ENU frame: 10,000 km; beyond it distances lose all meaning.
MAX_COORDINATE_M = 1.0e7
#: UAV ids name ROS topics (``uav_1/status``): a letter, then letters, digits and single underscores.
UAV_ID_PATTERN = re.compile(r"[A-Za-z](?:_?[A-Za-z0-9])*_?")


class ScenarioError(ConfigError):
    """A scenario that cannot be used; the message names the file and the field."""


def _check_coordinate(name: str, v: float) -> None:
    _check(name, v)
    if abs(v) > MAX_COORDINATE_M:
        raise ValueError(f"{name}: more than {MAX_COORDINATE_M:g} m from the origin (got {v:g})")


@dataclass(frozen=True)
class Sensor:
    """A ground sensor at local ENU ``(x, y)`` (m) with the inputs its priority derives from.

    Raises ValueError (``"field: why"``) when a field is out of its range."""

    id: int
    x: float
    y: float
    data_priority: float = 50.0  # 1..100, importance of the data itself
    read_cycle_s: float = 3600.0  # transmission period (s)
    residual_energy: float = 1.0  # battery left, 0..1
    last_read_s: float = 0.0  # time since the last read, before mission start (s)
    buffer_bytes: float = 1.0e6  # buffer size (bytes)
    buffer_fill: float = 0.5  # 0..1
    alive: bool = True
    priority: float | None = None  # explicit rho override, 1..100
    data_rate_Bps: float | None = None  # campaigns: bytes produced per second (None: campaign default)
    energy_drain_per_h: float | None = None  # campaigns: residual energy used per hour (None: campaign default)
    max_age_s: float | None = None  # campaigns: longest data age allowed (None: the campaign's max_age_cycles read cycles)

    def __post_init__(self) -> None:
        if isinstance(self.id, bool) or not isinstance(self.id, int) or not 0 <= self.id <= UINT32_MAX:
            raise ValueError(f"id: must be an integer in [0, {UINT32_MAX}] (uint32), got {kind(self.id)}")
        _check_coordinate("x", self.x)
        _check_coordinate("y", self.y)
        _check("data_priority", self.data_priority, 1.0, 100.0)
        _check("read_cycle_s", self.read_cycle_s, 0.0, strict_low=True)
        _check("residual_energy", self.residual_energy, 0.0, 1.0)
        _check("last_read_s", self.last_read_s, 0.0)
        _check("buffer_bytes", self.buffer_bytes, 0.0)
        _check("buffer_fill", self.buffer_fill, 0.0, 1.0)
        if self.priority is not None:
            _check("priority", self.priority, 1.0, 100.0)
        if self.data_rate_Bps is not None:
            _check("data_rate_Bps", self.data_rate_Bps, 0.0)
        if self.energy_drain_per_h is not None:
            _check("energy_drain_per_h", self.energy_drain_per_h, 0.0, 1.0)
        if self.max_age_s is not None:
            _check("max_age_s", self.max_age_s, 0.0, strict_low=True)

    @property
    def rho(self) -> float:
        """Priority in [1, 100]: the override if given, else :func:`derived_priority`."""
        return derived_priority(self) if self.priority is None else float(self.priority)

    @property
    def data_bytes(self) -> float:
        """Bytes waiting to be uploaded."""
        return self.buffer_bytes * self.buffer_fill


def derived_priority(sensor: Sensor) -> float:
    """``rho = 1 + 99 * (0.4 d + 0.3 o + 0.15 e + 0.15 b)``, clipped to [1, 100], with
    ``d = (data_priority - 1) / 99``, ``o = min(last_read / read_cycle, 2) / 2``,
    ``e = 1 - residual_energy`` and ``b = buffer_fill``.
    """
    w = PRIORITY_WEIGHTS
    d = (sensor.data_priority - 1.0) / 99.0
    o = min(sensor.last_read_s / sensor.read_cycle_s, OVERDUE_CAP) / OVERDUE_CAP
    e = 1.0 - sensor.residual_energy
    b = sensor.buffer_fill
    score = w["data"] * d + w["overdue"] * o + w["energy"] * e + w["buffer"] * b
    return float(min(100.0, max(1.0, 1.0 + 99.0 * score)))


@dataclass(frozen=True)
class Uav:
    """One UAV: where it starts, how fast it flies and how long its battery lasts.

    Raises ValueError (``"field: why"``) when a field is out of its range or the id is not a
    valid ROS name token."""

    id: str
    start_x: float
    start_y: float
    speed_mps: float = 10.0  # ground speed
    endurance_s: float = 3600.0  # T_max
    reserve_s: float = 0.0  # battery kept at landing
    t0_s: float = 30.0  # take-off + landing time
    altitude_m: float = 30.0

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not UAV_ID_PATTERN.fullmatch(self.id):
            raise ValueError(f"id: {kind(self.id)} is not a valid ROS name (a letter, then letters, digits "
                             "and single underscores)")
        _check_coordinate("start_x", self.start_x)
        _check_coordinate("start_y", self.start_y)
        _check("speed_mps", self.speed_mps, 0.0, strict_low=True)
        _check("endurance_s", self.endurance_s, 0.0, strict_low=True)
        _check("reserve_s", self.reserve_s, 0.0)
        if self.reserve_s >= self.endurance_s:
            raise ValueError(f"reserve_s: must be < endurance_s ({self.endurance_s:g}), got {self.reserve_s:g}")
        _check("t0_s", self.t0_s, 0.0)
        _check("altitude_m", self.altitude_m, 0.0, strict_low=True)

    @property
    def budget_s(self) -> float:
        """Usable time: ``T_max - reserve``."""
        return self.endurance_s - self.reserve_s


@dataclass(frozen=True)
class HoverModel:
    """Upload model: each sensor costs a hello/handshake plus its data at the link rate."""

    link_rate_Bps: float = 250_000.0  # bytes/s
    hello_s: float = 2.0  # per-sensor hello/handshake (s)
    hold_step_s: float = 0.0  # hovers rounded up to a multiple of this (s); 1 for ArduPilot, 0 = exact

    def __post_init__(self) -> None:
        _check("link_rate_Bps", self.link_rate_Bps, 0.0, strict_low=True)
        _check("hello_s", self.hello_s, 0.0)
        _check("hold_step_s", self.hold_step_s, 0.0)

    def hover_time(self, sensors: Iterable[Sensor]) -> float:
        """Seconds of hover needed to read ``sensors`` (rounded up to ``hold_step_s``)."""
        return self.hover_time_of(s.data_bytes for s in sensors)

    def hover_time_of(self, data_bytes: Iterable[float]) -> float:
        """Seconds of hover needed to read sensors holding ``data_bytes`` (rounded as :meth:`hover_time`)."""
        t = float(sum(self.hello_s + b / self.link_rate_Bps for b in data_bytes))
        if self.hold_step_s > 0 and t > 0:
            return float(math.ceil(t / self.hold_step_s - 1e-6) * self.hold_step_s)
        return t


@dataclass(frozen=True)
class Scenario:
    """A data-collection mission: bounds and origin of the local ENU frame, dock, fleet, sensors.

    Raises ValueError naming the field path of the file format (``sensors[3].x: outside the
    map bounds ...``) when the parts do not fit together."""

    name: str
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    origin_lat: float
    origin_lon: float
    origin_alt: float
    dock_x: float
    dock_y: float
    uavs: tuple[Uav, ...]
    sensors: tuple[Sensor, ...]
    hover: HoverModel = field(default_factory=HoverModel)
    link_range_m: float = 100.0
    airspace: Airspace = field(default_factory=Airspace)  # geofence and no-fly zones (none: fly anywhere)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a non-empty string, got {kind(self.name)}")
        for key in ("x_min", "x_max", "y_min", "y_max"):
            _check_coordinate(f"bounds.{key}", getattr(self, key))
        if self.x_max <= self.x_min:
            raise ValueError(f"bounds.x_max: must be > x_min ({self.x_min:g})")
        if self.y_max <= self.y_min:
            raise ValueError(f"bounds.y_max: must be > y_min ({self.y_min:g})")
        _check("origin.lat", self.origin_lat, -90.0, 90.0)
        _check("origin.lon", self.origin_lon, -180.0, 180.0)
        _check("origin.alt", self.origin_alt)
        self.check_position("dock", self.dock_x, self.dock_y)
        _check("link_range_m", self.link_range_m, 0.0, strict_low=True)
        if not self.uavs:
            raise ValueError("uavs: at least one UAV is required")
        for i, u in enumerate(self.uavs):
            self.check_position(f"uavs[{i}].start", u.start_x, u.start_y)
        for i, s in enumerate(self.sensors):
            self.check_position(f"sensors[{i}]", s.x, s.y)
        check_unique("uavs", [u.id for u in self.uavs])
        check_unique("sensors", [s.id for s in self.sensors])
        self._check_airspace()

    def _check_airspace(self) -> None:
        """Raise ``ValueError("sensors[3]: inside no_fly[1]")`` for a dock, start or sensor where
        no UAV may fly."""
        if not isinstance(self.airspace, Airspace):
            raise ValueError(f"airspace: expected Airspace, got {type(self.airspace).__name__}")
        if self.airspace.empty:
            return
        paths = ["dock"] + [f"uavs[{i}].start" for i in range(len(self.uavs))] + \
            [f"sensors[{i}]" for i in range(len(self.sensors))]
        xy = [(self.dock_x, self.dock_y)] + [(u.start_x, u.start_y) for u in self.uavs] + \
            [(s.x, s.y) for s in self.sensors]
        for path, reason in zip(paths, self.airspace.reasons(np.array(xy))):
            if reason is not None:
                raise ValueError(f"{path}: {reason}")

    def check_position(self, path: str, x: float, y: float) -> None:
        """Raise ``ValueError("path.x: outside the map bounds ...")`` unless ``(x, y)`` is on the map."""
        for key, v, lo, hi in (("x", x, self.x_min, self.x_max), ("y", y, self.y_min, self.y_max)):
            if not lo <= v <= hi:
                raise ValueError(f"{path}.{key}: outside the map bounds ({key} in [{lo:g}, {hi:g}], got {v:g})")

    def to_geodetic(self, x: float, y: float) -> tuple[float, float]:
        """(lat, lon) in degrees of local ENU ``(x, y)`` metres."""
        lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, self.origin_lat, self.origin_lon, self.origin_alt)
        return float(lat), float(lon)

    def to_geodetic_many(self, xy: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
        """:meth:`to_geodetic` of many points in one vectorised call (the same values, far faster)."""
        if not xy:
            return []
        x, y = np.asarray(xy, dtype=float).T
        lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, self.origin_lat, self.origin_lon, self.origin_alt)
        return [(float(a), float(b)) for a, b in zip(np.atleast_1d(lat), np.atleast_1d(lon))]

    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        """Local ENU ``(x, y)`` metres of (lat, lon) degrees."""
        return _to_local(lat, lon, self.origin_lat, self.origin_lon, self.origin_alt)

    def sensor(self, sensor_id: int) -> Sensor:
        """The sensor with id ``sensor_id`` (KeyError if none)."""
        return self._by_id[sensor_id]

    @cached_property
    def _by_id(self) -> dict[int, Sensor]:
        return {s.id: s for s in self.sensors}

    def uav(self, uav_id: str) -> Uav:
        """The UAV with id ``uav_id`` (KeyError if none)."""
        return {u.id: u for u in self.uavs}[uav_id]

    @property
    def alive_sensors(self) -> tuple[Sensor, ...]:
        """Sensors that can still be read."""
        return tuple(s for s in self.sensors if s.alive)


def _to_local(lat: float, lon: float, origin_lat: float, origin_lon: float, origin_alt: float) -> tuple[float, float]:
    e, n, _ = pymap3d.geodetic2enu(lat, lon, origin_alt, origin_lat, origin_lon, origin_alt)
    return float(e), float(n)


# --------------------------------------------------------------------------- reading

#: Scenario files larger than this are refused before parsing (10,000 sensors take about 2.3 MiB;
#: parsing 8 MiB, then refusing its sensor count, takes about 10 s).
MAX_FILE_BYTES = 8 * 2**20
#: Most sensors a scenario file may hold: the pipeline plans 10,000 within about a minute.
MAX_SENSORS = 10_000

# The file's layout as typed models, read by a cattrs converter: sensors and the hover model
# are read as their own classes; the rest has a model of its own shape (``start: {x, y}``,
# ``bounds: {...}``) that builds the scenario's classes. A field absent or null takes its default.


@attrs.frozen
class _Point:
    x: float
    y: float


@attrs.frozen
class _Bounds:
    x_min: float
    x_max: float
    y_min: float
    y_max: float


@attrs.frozen
class _Origin:
    lat: float
    lon: float
    alt: float = 0.0

    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        return _to_local(lat, lon, self.lat, self.lon, self.alt)


@attrs.frozen
class _UavFile:
    id: str
    start: _Point
    speed_mps: float = Uav.speed_mps
    endurance_s: float = Uav.endurance_s
    reserve_s: float = Uav.reserve_s
    t0_s: float = Uav.t0_s
    altitude_m: float = Uav.altitude_m


@attrs.frozen
class _Vertex:
    """One ``[x, y]`` (m) or ``[lat, lon]`` (degrees) pair of a polygon."""

    a: float
    b: float


def _latlon(key: str, lat: float, lon: float, to_local: Callable[[float, float], tuple[float, float]]
            ) -> tuple[float, float]:
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"{key}: not a latitude, longitude in degrees ({lat:g}, {lon:g})")
    return to_local(lat, lon)


@attrs.frozen
class _Polygon:
    """A geofence: ``polygon`` ([[x, y], ...] m) or ``polygon_latlon`` ([[lat, lon], ...] degrees)."""

    polygon: tuple[_Vertex, ...] | None = None
    polygon_latlon: tuple[_Vertex, ...] | None = None

    def vertices(self, origin: _Origin) -> tuple[tuple[float, float], ...]:
        """The vertices in local metres (``ValueError`` naming the field when not one list)."""
        if (self.polygon is None) == (self.polygon_latlon is None):
            raise Invalid("expected one of polygon ([[x, y], ...] m) or polygon_latlon ([[lat, lon], ...] degrees)")
        if self.polygon is not None:
            return tuple((p.a, p.b) for p in self.polygon)
        return tuple(_latlon(f"polygon_latlon[{i}]", p.a, p.b, origin.to_local)
                     for i, p in enumerate(self.polygon_latlon))


@attrs.frozen
class _Circle:
    radius_m: float
    x: float | None = None
    y: float | None = None
    lat: float | None = None
    lon: float | None = None

    def zone(self, origin: _Origin) -> NoFlyCircle:
        if (self.x is not None or self.y is not None) == (self.lat is not None or self.lon is not None):
            raise Invalid("expected x, y (m) or lat, lon (degrees)")
        for key in ("x", "y") if self.lat is None else ("lat", "lon"):
            if getattr(self, key) is None:
                raise ValueError(f"{key}: required field is missing")
        x, y = (self.x, self.y) if self.lat is None else _latlon("lat", self.lat, self.lon, origin.to_local)
        return NoFlyCircle(x, y, self.radius_m)


@attrs.frozen
class _Zone(_Polygon):
    """A no-fly zone: a polygon as for :class:`_Polygon`, or a ``circle``."""

    circle: _Circle | None = None

    def zone(self, origin: _Origin) -> NoFlyPolygon | NoFlyCircle:
        if self.circle is None:
            vertices = self.vertices(origin)
            try:
                return NoFlyPolygon(vertices)
            except ValueError as exc:  # "polygon intersects itself": about the zone, not a field
                raise Invalid(str(exc)) from None
        if self.polygon is not None or self.polygon_latlon is not None:
            raise ValueError("circle: a zone is one of polygon, polygon_latlon or circle")
        try:
            return self.circle.zone(origin)
        except ValueError as exc:
            raise ValueError(joined("circle", exc)) from None


@attrs.frozen
class _ScenarioFile:
    name: str
    bounds: _Bounds
    origin: _Origin
    dock: _Point
    uavs: tuple[_UavFile, ...]
    sensors: tuple[Sensor, ...]
    link_range_m: float = Scenario.link_range_m
    hover: HoverModel = attrs.Factory(HoverModel)
    geofence: _Polygon | None = None
    no_fly: tuple[_Zone, ...] = ()
    airspace_margin_m: float = DEFAULT_MARGIN_M

    def scenario(self) -> Scenario:
        """The scenario; ``ValueError`` naming the field path when its parts do not fit."""
        uavs = []
        for i, u in enumerate(self.uavs):
            try:
                uavs.append(Uav(u.id, u.start.x, u.start.y, u.speed_mps, u.endurance_s, u.reserve_s, u.t0_s,
                                u.altitude_m))
            except ValueError as exc:
                raise ValueError(joined(f"uavs[{i}]", exc)) from None
        b, o = self.bounds, self.origin
        return Scenario(self.name, b.x_min, b.x_max, b.y_min, b.y_max, o.lat, o.lon, o.alt, self.dock.x, self.dock.y,
                        tuple(uavs), self.sensors, self.hover, self.link_range_m, self.airspace())

    def airspace(self) -> Airspace:
        """The ``geofence``, ``no_fly`` and ``airspace_margin_m`` fields, lat/lon made local metres."""
        try:
            fence = None if self.geofence is None else self.geofence.vertices(self.origin)
        except ValueError as exc:
            raise ValueError(joined("geofence", exc)) from None
        zones = []
        for i, z in enumerate(self.no_fly):
            try:
                zones.append(z.zone(self.origin))
            except ValueError as exc:
                raise ValueError(joined(f"no_fly[{i}]", exc)) from None
        if self.airspace_margin_m < 0:
            raise ValueError(f"airspace_margin_m: must be >= 0 (got {self.airspace_margin_m:g})")
        return Airspace(fence, tuple(zones), self.airspace_margin_m)


def _vertex(v: Any, _: type) -> _Vertex:
    if not (isinstance(v, list) and len(v) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
        raise Invalid(f"expected two finite numbers, got {kind(v)}")
    return _Vertex(float(v[0]), float(v[1]))


_READER = ModelReader(
    (_ScenarioFile, _Point, _Bounds, _Origin, _UavFile, _Polygon, _Zone, _Circle, Sensor, HoverModel),
    hooks={_Vertex: _vertex}, limits={Sensor: MAX_SENSORS})


def scenario_from_dict(d: Any, source: str = "<dict>") -> Scenario:
    """Validate the mapping ``d`` (the parsed YAML) and build a :class:`Scenario`.

    Raises :class:`ScenarioError` ``"source: field.path: why"`` for the first bad field."""
    try:
        return _READER.read(d, _ScenarioFile).scenario()
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser when there is one
    """The safe loader, refusing a key given twice in one mapping."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, (str, int, float, bool)):
                continue
            if key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file.

    Raises :class:`ScenarioError` naming the file (and the line or field): unreadable, larger
    than :data:`MAX_FILE_BYTES`, not UTF-8, not YAML, or a field out of range."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{path}: {size / 2**20:.1f} MiB, larger than the limit of a scenario file, "
                                f"{MAX_FILE_BYTES // 2**20} MiB")
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ScenarioError(f"{path}: line {line}: byte 0x{raw[exc.start]:02x} is not UTF-8 text") from None
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise ScenarioError(f"{path}: {where}: invalid YAML: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: invalid YAML: {str(exc)[:120]}") from None
    return scenario_from_dict(data, source=str(path))


# --------------------------------------------------------------------------- writing


def scenario_to_dict(scenario: Scenario) -> dict:
    """The mapping :func:`scenario_from_dict` reads back into an equal scenario."""
    s = scenario
    return {
        "name": s.name,
        "bounds": {"x_min": s.x_min, "x_max": s.x_max, "y_min": s.y_min, "y_max": s.y_max},
        "origin": {"lat": s.origin_lat, "lon": s.origin_lon, "alt": s.origin_alt},
        "dock": {"x": s.dock_x, "y": s.dock_y},
        "link_range_m": s.link_range_m,
        "hover": {k: v for k, v in _fields_set(s.hover).items() if k != "hold_step_s" or v},
        "uavs": [
            {"id": u.id, "start": {"x": u.start_x, "y": u.start_y}, "speed_mps": u.speed_mps,
             "endurance_s": u.endurance_s, "reserve_s": u.reserve_s, "t0_s": u.t0_s,
             "altitude_m": u.altitude_m}
            for u in s.uavs
        ],
        "sensors": [_fields_set(x) for x in s.sensors],
        **_airspace_dict(s.airspace),
    }


def _airspace_dict(a: Airspace) -> dict:
    if a.empty:
        return {}
    d: dict = {"airspace_margin_m": a.margin_m}
    if a.geofence is not None:
        d["geofence"] = {"polygon": [list(p) for p in a.geofence]}
    if a.no_fly:
        d["no_fly"] = [{"polygon": [list(p) for p in z.vertices]} if isinstance(z, NoFlyPolygon)
                       else {"circle": {"x": z.x, "y": z.y, "radius_m": z.radius_m}} for z in a.no_fly]
    return d


def _fields_set(obj: Any) -> dict:
    """The fields of the dataclass ``obj`` that are not None, in their order (the file's keys)."""
    return {f.name: getattr(obj, f.name) for f in fields(obj) if getattr(obj, f.name) is not None}


class _Flow(dict):
    """A mapping written on one line."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(_Flow, lambda dumper, data: dumper.represent_mapping(
    "tag:yaml.org,2002:map", data.items(), flow_style=True))


def save_scenario(scenario: Scenario, path: str | Path, header: str = "") -> None:
    """Write ``scenario`` as YAML (one line per UAV and sensor), after ``header`` comment lines."""
    d = scenario_to_dict(scenario)
    d["uavs"] = [_Flow(u, start=_Flow(u["start"])) for u in d["uavs"]]
    d["sensors"] = [_Flow(x) for x in d["sensors"]]
    for key in ("bounds", "origin", "dock", "hover"):
        d[key] = _Flow(d[key])
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    body = yaml.dump(d, Dumper=_Dumper, sort_keys=False, width=1000, default_flow_style=False)
    Path(path).write_text(comment + body)
