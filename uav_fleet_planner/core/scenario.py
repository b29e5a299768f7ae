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
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pymap3d
import yaml

from .airspace import DEFAULT_MARGIN_M, Airspace, NoFlyCircle, NoFlyPolygon
from .errors import ConfigError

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


def _check(name: str, v: float, low: float | None = None, high: float | None = None,
           strict_low: bool = False) -> None:
    """Raise ``ValueError("name: ...")`` unless ``v`` is a finite number within the bounds."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{name}: expected a number, got {_kind(v)}")
    if not math.isfinite(v):
        raise ValueError(f"{name}: not a finite number ({v})")
    if low is not None and (v <= low if strict_low else v < low):
        raise ValueError(f"{name}: must be {'>' if strict_low else '>='} {low:g} (got {v:g})")
    if high is not None and v > high:
        raise ValueError(f"{name}: must be <= {high:g} (got {v:g})")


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
            raise ValueError(f"id: must be an integer in [0, {UINT32_MAX}] (uint32), got {_kind(self.id)}")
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
            raise ValueError(f"id: {_kind(self.id)} is not a valid ROS name (a letter, then letters, digits "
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
        t = float(sum(self.hello_s + s.data_bytes / self.link_rate_Bps for s in sensors))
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
            raise ValueError(f"name: expected a non-empty string, got {_kind(self.name)}")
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
        _unique("uavs", [u.id for u in self.uavs])
        _unique("sensors", [s.id for s in self.sensors])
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


def _unique(key: str, ids: list) -> None:
    seen: dict = {}
    for i, v in enumerate(ids):
        if v in seen:
            raise ValueError(f"{key}[{i}].id: duplicate id {v!r} (also {key}[{seen[v]}])")
        seen[v] = i


def _kind(v: Any) -> str:
    """The type and a short repr of ``v`` (at most about 60 characters) for error messages."""
    if isinstance(v, (dict, list)):
        return type(v).__name__
    text = repr(v)
    return f"{type(v).__name__} {text if len(text) <= 60 else text[:57] + '...'}"


# --------------------------------------------------------------------------- reading


_MISSING = object()
#: Scenario files larger than this are refused before parsing (10,000 sensors take about 2.3 MiB;
#: parsing 8 MiB, then refusing its sensor count, takes about 10 s).
MAX_FILE_BYTES = 8 * 2**20
#: Most sensors a scenario file may hold: the pipeline plans 10,000 within about a minute.
MAX_SENSORS = 10_000


class _Fields:
    """One mapping of a scenario file; reads typed fields and names ``source: path.key`` in errors."""

    def __init__(self, data: Any, path: str, source: str):
        if not isinstance(data, dict):
            raise ScenarioError(f"{source}: {path or '<top level>'}: expected a mapping, got {_kind(data)}")
        self.data, self.path, self.source = data, path, source

    def name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {self.name(key)}: {message}")

    def build(self, cls: type, *args: Any, **kwargs: Any) -> Any:
        """``cls(*args, **kwargs)``, its ValueError ("field: why") prefixed with this mapping's path."""
        try:
            return cls(*args, **kwargs)
        except ValueError as exc:
            raise ScenarioError(f"{self.source}: {self.name(str(exc))}") from None

    def get(self, key: str, default: Any) -> Any:
        if key in self.data and self.data[key] is not None:
            return self.data[key]
        if default is _MISSING:
            raise self.fail(key, "required field is missing")
        return default

    def number(self, key: str, default: Any = _MISSING) -> float:
        v = self.get(key, default)
        try:
            _check(key, v)
        except ValueError as exc:
            raise ScenarioError(f"{self.source}: {self.name(str(exc))}") from None
        return float(v)

    def integer(self, key: str) -> int:
        v = self.get(key, _MISSING)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(key, f"expected an integer, got {_kind(v)}")
        return int(v)

    def string(self, key: str) -> str:
        v = self.get(key, _MISSING)
        if not isinstance(v, str) or not v:
            raise self.fail(key, f"expected a non-empty string, got {_kind(v)}")
        return v

    def boolean(self, key: str, default: bool) -> bool:
        v = self.get(key, default)
        if not isinstance(v, bool):
            raise self.fail(key, f"expected true or false, got {_kind(v)}")
        return v

    def sub(self, key: str) -> "_Fields":
        return _Fields(self.get(key, _MISSING), self.name(key), self.source)

    def items(self, key: str) -> list["_Fields"]:
        v = self.get(key, _MISSING)
        if not isinstance(v, list):
            raise self.fail(key, f"expected a list, got {_kind(v)}")
        return [_Fields(item, f"{self.name(key)}[{i}]", self.source) for i, item in enumerate(v)]

    def only(self, *keys: str) -> None:
        for key in self.data:
            if key not in keys:
                raise self.fail(str(key)[:60], f"unknown field (expected one of: {', '.join(keys)})")


def scenario_from_dict(d: Any, source: str = "<dict>") -> Scenario:
    """Validate the mapping ``d`` (the parsed YAML) and build a :class:`Scenario`."""
    top = _Fields(d, "", source)
    top.only("name", "bounds", "origin", "dock", "link_range_m", "hover", "uavs", "sensors",
             "geofence", "no_fly", "airspace_margin_m")
    b = top.sub("bounds")
    b.only("x_min", "x_max", "y_min", "y_max")
    o = top.sub("origin")
    o.only("lat", "lon", "alt")
    dock = top.sub("dock")
    dock.only("x", "y")
    h = _Fields(top.get("hover", {}), "hover", source)
    h.only("link_rate_Bps", "hello_s", "hold_step_s")
    hover = h.build(HoverModel, h.number("link_rate_Bps", HoverModel.link_rate_Bps),
                    h.number("hello_s", HoverModel.hello_s), h.number("hold_step_s", HoverModel.hold_step_s))

    uavs = []
    for u in top.items("uavs"):
        u.only("id", "start", "speed_mps", "endurance_s", "reserve_s", "t0_s", "altitude_m")
        start = u.sub("start")
        start.only("x", "y")
        uavs.append(u.build(
            Uav, u.string("id"), start.number("x"), start.number("y"),
            speed_mps=u.number("speed_mps", Uav.speed_mps), endurance_s=u.number("endurance_s", Uav.endurance_s),
            reserve_s=u.number("reserve_s", Uav.reserve_s), t0_s=u.number("t0_s", Uav.t0_s),
            altitude_m=u.number("altitude_m", Uav.altitude_m)))

    sensor_items = top.items("sensors")
    if len(sensor_items) > MAX_SENSORS:
        raise top.fail("sensors", f"{len(sensor_items)} sensors, more than the limit of {MAX_SENSORS}")
    sensors = []
    for s in sensor_items:
        s.only("id", "x", "y", "data_priority", "read_cycle_s", "residual_energy", "last_read_s",
               "buffer_bytes", "buffer_fill", "alive", "priority", "data_rate_Bps", "energy_drain_per_h", "max_age_s")
        sensors.append(s.build(
            Sensor, s.integer("id"), s.number("x"), s.number("y"),
            data_priority=s.number("data_priority", Sensor.data_priority),
            read_cycle_s=s.number("read_cycle_s", Sensor.read_cycle_s),
            residual_energy=s.number("residual_energy", Sensor.residual_energy),
            last_read_s=s.number("last_read_s", Sensor.last_read_s),
            buffer_bytes=s.number("buffer_bytes", Sensor.buffer_bytes),
            buffer_fill=s.number("buffer_fill", Sensor.buffer_fill),
            alive=s.boolean("alive", Sensor.alive),
            priority=s.number("priority", None) if s.data.get("priority") is not None else None,
            data_rate_Bps=s.number("data_rate_Bps", None) if s.data.get("data_rate_Bps") is not None else None,
            energy_drain_per_h=(s.number("energy_drain_per_h", None)
                                if s.data.get("energy_drain_per_h") is not None else None),
            max_age_s=s.number("max_age_s", None) if s.data.get("max_age_s") is not None else None,
        ))

    return top.build(
        Scenario, name=top.string("name"), x_min=b.number("x_min"), x_max=b.number("x_max"),
        y_min=b.number("y_min"), y_max=b.number("y_max"), origin_lat=o.number("lat"), origin_lon=o.number("lon"),
        origin_alt=o.number("alt", 0.0), dock_x=dock.number("x"), dock_y=dock.number("y"), uavs=tuple(uavs),
        sensors=tuple(sensors), hover=hover, link_range_m=top.number("link_range_m", Scenario.link_range_m),
        airspace=_airspace(top, o),
    )


def _airspace(top: _Fields, origin: _Fields) -> Airspace:
    """The ``geofence``, ``no_fly`` and ``airspace_margin_m`` fields, lat/lon made local metres."""
    def local(lat: float, lon: float) -> tuple[float, float]:
        return _to_local(lat, lon, origin.number("lat"), origin.number("lon"), origin.number("alt", 0.0))

    def polygon(f: _Fields) -> tuple:
        """The ``polygon`` ([[x, y], ...] m) or ``polygon_latlon`` ([[lat, lon], ...] degrees) of ``f``."""
        if ("polygon" in f.data) == ("polygon_latlon" in f.data):
            raise ScenarioError(f"{f.source}: {f.path}: expected one of polygon ([[x, y], ...] m) or "
                                "polygon_latlon ([[lat, lon], ...] degrees)")
        key = "polygon" if "polygon" in f.data else "polygon_latlon"
        points = f.get(key, _MISSING)
        if not isinstance(points, list):
            raise f.fail(key, f"expected a list of [x, y] pairs, got {_kind(points)}")
        for i, p in enumerate(points):
            if not (isinstance(p, list) and len(p) == 2 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in p)):
                raise f.fail(f"{key}[{i}]", f"expected two finite numbers, got {_kind(p)}")
        if key == "polygon_latlon":
            for i, (lat, lon) in enumerate(points):
                if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                    raise f.fail(f"{key}[{i}]", f"not a latitude, longitude in degrees ({lat:g}, {lon:g})")
            points = [local(lat, lon) for lat, lon in points]
        return tuple((float(x), float(y)) for x, y in points)

    def zone(f: _Fields) -> NoFlyPolygon | NoFlyCircle:
        f.only("polygon", "polygon_latlon", "circle")
        if "circle" in f.data:
            if len(f.data) > 1:
                raise f.fail("circle", "a zone is one of polygon, polygon_latlon or circle")
            c = f.sub("circle")
            c.only("x", "y", "lat", "lon", "radius_m")
            if ("x" in c.data or "y" in c.data) == ("lat" in c.data or "lon" in c.data):
                raise ScenarioError(f"{c.source}: {c.path}: expected x, y (m) or lat, lon (degrees)")
            if "lat" in c.data:
                lat, lon = c.number("lat"), c.number("lon")
                if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                    raise c.fail("lat", f"not a latitude, longitude in degrees ({lat:g}, {lon:g})")
                x, y = local(lat, lon)
            else:
                x, y = c.number("x"), c.number("y")
            return c.build(NoFlyCircle, x, y, c.number("radius_m"))
        vertices = polygon(f)
        try:
            return NoFlyPolygon(vertices)
        except ValueError as exc:
            raise ScenarioError(f"{f.source}: {f.path}: {exc}") from None

    fence = None
    if top.data.get("geofence") is not None:
        g = top.sub("geofence")
        g.only("polygon", "polygon_latlon")
        fence = polygon(g)
    zones = [zone(z) for z in top.items("no_fly")] if top.data.get("no_fly") is not None else []
    margin = top.number("airspace_margin_m", DEFAULT_MARGIN_M)
    if margin < 0:
        raise top.fail("airspace_margin_m", f"must be >= 0 (got {margin:g})")
    return top.build(Airspace, fence, tuple(zones), margin)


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
        "hover": {"link_rate_Bps": s.hover.link_rate_Bps, "hello_s": s.hover.hello_s,
                  **({"hold_step_s": s.hover.hold_step_s} if s.hover.hold_step_s else {})},
        "uavs": [
            {"id": u.id, "start": {"x": u.start_x, "y": u.start_y}, "speed_mps": u.speed_mps,
             "endurance_s": u.endurance_s, "reserve_s": u.reserve_s, "t0_s": u.t0_s,
             "altitude_m": u.altitude_m}
            for u in s.uavs
        ],
        "sensors": [_sensor_dict(x) for x in s.sensors],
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


def _sensor_dict(s: Sensor) -> dict:
    d = {"id": s.id, "x": s.x, "y": s.y, "data_priority": s.data_priority, "read_cycle_s": s.read_cycle_s,
         "residual_energy": s.residual_energy, "last_read_s": s.last_read_s, "buffer_bytes": s.buffer_bytes,
         "buffer_fill": s.buffer_fill, "alive": s.alive}
    for key in ("priority", "data_rate_Bps", "energy_drain_per_h", "max_age_s"):
        if getattr(s, key) is not None:
            d[key] = getattr(s, key)
    return d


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
