"""The mission scenario: map, sensor network, fleet and hover/upload model, read from YAML.

The file format is described field by field in ``config/scenarios/README.md``. Every
error in a scenario raises :class:`ScenarioError` whose message names the file and the
field path, e.g. ``scenario.yaml: sensors[3].x: not a finite number (nan)``.

Sensor priority ``rho`` in [1, 100] (the paper's impact factor) is derived from the
sensor's inputs by :func:`derived_priority` unless the sensor gives an explicit ``priority``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable

import pymap3d
import yaml

#: Weights of the derived priority (sum to 1): data priority, overdue-ness, low energy, buffer fill.
PRIORITY_WEIGHTS = {"data": 0.4, "overdue": 0.3, "energy": 0.15, "buffer": 0.15}
#: Overdue-ness ``last_read_s / read_cycle_s`` saturates at this ratio.
OVERDUE_CAP = 2.0


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class Sensor:
    """A ground sensor at local ENU ``(x, y)`` (m) with the inputs its priority derives from."""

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
    """One UAV: where it starts, how fast it flies and how long its battery lasts."""

    id: str
    start_x: float
    start_y: float
    speed_mps: float = 10.0  # ground speed
    endurance_s: float = 3600.0  # T_max
    reserve_s: float = 0.0  # battery kept at landing
    t0_s: float = 30.0  # take-off + landing time
    altitude_m: float = 30.0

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

    def hover_time(self, sensors: Iterable[Sensor]) -> float:
        """Seconds of hover needed to read ``sensors`` (rounded up to ``hold_step_s``)."""
        t = float(sum(self.hello_s + s.data_bytes / self.link_rate_Bps for s in sensors))
        if self.hold_step_s > 0 and t > 0:
            return float(math.ceil(t / self.hold_step_s - 1e-6) * self.hold_step_s)
        return t


@dataclass(frozen=True)
class Scenario:
    """A data-collection mission: bounds and origin of the local ENU frame, dock, fleet, sensors."""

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

    def to_geodetic(self, x: float, y: float) -> tuple[float, float]:
        """(lat, lon) in degrees of local ENU ``(x, y)`` metres."""
        lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, self.origin_lat, self.origin_lon, self.origin_alt)
        return float(lat), float(lon)

    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        """Local ENU ``(x, y)`` metres of (lat, lon) degrees."""
        e, n, _ = pymap3d.geodetic2enu(lat, lon, self.origin_alt, self.origin_lat, self.origin_lon, self.origin_alt)
        return float(e), float(n)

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


# --------------------------------------------------------------------------- reading


_MISSING = object()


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

    def get(self, key: str, default: Any) -> Any:
        if key in self.data and self.data[key] is not None:
            return self.data[key]
        if default is _MISSING:
            raise self.fail(key, "required field is missing")
        return default

    def number(self, key: str, default: Any = _MISSING, low: float | None = None,
               high: float | None = None, strict_low: bool = False) -> float:
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(key, f"expected a number, got {_kind(v)}")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail(key, f"not a finite number ({v})")
        if low is not None and (v <= low if strict_low else v < low):
            raise self.fail(key, f"must be {'>' if strict_low else '>='} {low:g} (got {v:g})")
        if high is not None and v > high:
            raise self.fail(key, f"must be <= {high:g} (got {v:g})")
        return v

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
                raise self.fail(str(key), f"unknown field (expected one of: {', '.join(keys)})")


def _kind(v: Any) -> str:
    return f"{type(v).__name__} {v!r}" if not isinstance(v, (dict, list)) else type(v).__name__


def _in_bounds(f: _Fields, key: str, v: float, lo: float, hi: float) -> None:
    if not lo <= v <= hi:
        raise f.fail(key, f"outside the map bounds ({key} in [{lo:g}, {hi:g}], got {v:g})")


def scenario_from_dict(d: Any, source: str = "<dict>") -> Scenario:
    """Validate the mapping ``d`` (the parsed YAML) and build a :class:`Scenario`."""
    top = _Fields(d, "", source)
    top.only("name", "bounds", "origin", "dock", "link_range_m", "hover", "uavs", "sensors")
    b = top.sub("bounds")
    b.only("x_min", "x_max", "y_min", "y_max")
    x_min, x_max, y_min, y_max = (b.number(k) for k in ("x_min", "x_max", "y_min", "y_max"))
    if x_max <= x_min:
        raise b.fail("x_max", f"must be > x_min ({x_min:g})")
    if y_max <= y_min:
        raise b.fail("y_max", f"must be > y_min ({y_min:g})")
    o = top.sub("origin")
    o.only("lat", "lon", "alt")
    dock = top.sub("dock")
    dock.only("x", "y")
    dock_x, dock_y = dock.number("x"), dock.number("y")
    _in_bounds(dock, "x", dock_x, x_min, x_max)
    _in_bounds(dock, "y", dock_y, y_min, y_max)
    h = _Fields(top.get("hover", {}), "hover", source)
    h.only("link_rate_Bps", "hello_s", "hold_step_s")
    hover = HoverModel(h.number("link_rate_Bps", HoverModel.link_rate_Bps, low=0.0, strict_low=True),
                       h.number("hello_s", HoverModel.hello_s, low=0.0),
                       h.number("hold_step_s", HoverModel.hold_step_s, low=0.0))

    uavs = []
    for u in top.items("uavs"):
        u.only("id", "start", "speed_mps", "endurance_s", "reserve_s", "t0_s", "altitude_m")
        start = u.sub("start")
        start.only("x", "y")
        sx, sy = start.number("x"), start.number("y")
        _in_bounds(start, "x", sx, x_min, x_max)
        _in_bounds(start, "y", sy, y_min, y_max)
        endurance = u.number("endurance_s", Uav.endurance_s, low=0.0, strict_low=True)
        reserve = u.number("reserve_s", Uav.reserve_s, low=0.0)
        if reserve >= endurance:
            raise u.fail("reserve_s", f"must be < endurance_s ({endurance:g}), got {reserve:g}")
        uavs.append(Uav(u.string("id"), sx, sy, u.number("speed_mps", Uav.speed_mps, low=0.0, strict_low=True),
                        endurance, reserve, u.number("t0_s", Uav.t0_s, low=0.0),
                        u.number("altitude_m", Uav.altitude_m, low=0.0, strict_low=True)))
    if not uavs:
        raise top.fail("uavs", "at least one UAV is required")
    _unique(top, "uavs", [u.id for u in uavs])

    sensors = []
    for s in top.items("sensors"):
        s.only("id", "x", "y", "data_priority", "read_cycle_s", "residual_energy", "last_read_s",
               "buffer_bytes", "buffer_fill", "alive", "priority")
        x, y = s.number("x"), s.number("y")
        _in_bounds(s, "x", x, x_min, x_max)
        _in_bounds(s, "y", y, y_min, y_max)
        override = s.number("priority", None, low=1.0, high=100.0) if s.data.get("priority") is not None else None
        sensors.append(Sensor(
            s.integer("id"), x, y,
            data_priority=s.number("data_priority", Sensor.data_priority, low=1.0, high=100.0),
            read_cycle_s=s.number("read_cycle_s", Sensor.read_cycle_s, low=0.0, strict_low=True),
            residual_energy=s.number("residual_energy", Sensor.residual_energy, low=0.0, high=1.0),
            last_read_s=s.number("last_read_s", Sensor.last_read_s, low=0.0),
            buffer_bytes=s.number("buffer_bytes", Sensor.buffer_bytes, low=0.0),
            buffer_fill=s.number("buffer_fill", Sensor.buffer_fill, low=0.0, high=1.0),
            alive=s.boolean("alive", Sensor.alive),
            priority=override,
        ))
    _unique(top, "sensors", [s.id for s in sensors])

    return Scenario(
        name=top.string("name"), x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max,
        origin_lat=o.number("lat", low=-90.0, high=90.0), origin_lon=o.number("lon", low=-180.0, high=180.0),
        origin_alt=o.number("alt", 0.0), dock_x=dock_x, dock_y=dock_y, uavs=tuple(uavs),
        sensors=tuple(sensors), hover=hover,
        link_range_m=top.number("link_range_m", Scenario.link_range_m, low=0.0, strict_low=True),
    )


def _unique(top: _Fields, key: str, ids: list) -> None:
    seen: dict = {}
    for i, v in enumerate(ids):
        if v in seen:
            raise ScenarioError(f"{top.source}: {key}[{i}].id: duplicate id {v!r} (also {key}[{seen[v]}])")
        seen[v] = i


class _Loader(yaml.SafeLoader):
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
    """Read and validate a scenario YAML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from exc
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise ScenarioError(f"{path}: {where}: invalid YAML: {exc.problem or exc.context}") from exc
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: invalid YAML: {exc}") from exc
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
    }


def _sensor_dict(s: Sensor) -> dict:
    d = {"id": s.id, "x": s.x, "y": s.y, "data_priority": s.data_priority, "read_cycle_s": s.read_cycle_s,
         "residual_energy": s.residual_energy, "last_read_s": s.last_read_s, "buffer_bytes": s.buffer_bytes,
         "buffer_fill": s.buffer_fill, "alive": s.alive}
    if s.priority is not None:
        d["priority"] = s.priority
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
