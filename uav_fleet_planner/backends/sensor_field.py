"""Simulated ground sensors: the ones a simulated UAV says "hello" to and reads data from.

A sensor sleeps until it hears a hello from a UAV within ``link_range_m`` (horizontal
distance), answers, and uploads its buffer at ``link_rate_Bps`` over the line-of-sight link.
Everything is deterministic; the node builds the field from the scenario and keeps it to
the planner's network (sensors added or dead at run time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterable


@dataclass
class SimulatedSensor:
    """One ground sensor with ``data_bytes`` waiting in its buffer."""

    id: int
    x: float  # local ENU east (m)
    y: float  # local ENU north (m)
    data_bytes: float
    alive: bool = True


@dataclass(frozen=True)
class HelloReply:
    """A sensor's answer to a hello: how much data it is about to upload."""

    sensor_id: int
    data_bytes: float
    distance_m: float


class SensorField:
    """The sensors of one simulated world and the link model that connects them to UAVs."""

    def __init__(
        self,
        sensors: Iterable[SimulatedSensor],
        link_range_m: float,
        link_rate_Bps: float,
        hello_s: float,
    ) -> None:
        if link_range_m < 0 or link_rate_Bps <= 0 or hello_s < 0:
            raise ValueError("need link_range_m >= 0, link_rate_Bps > 0 and hello_s >= 0")
        self.link_range_m = link_range_m
        self.link_rate_Bps = link_rate_Bps
        self.hello_s = hello_s
        self._sensors: dict[int, SimulatedSensor] = {}
        for s in sensors:
            if s.id in self._sensors:
                raise ValueError(f"duplicate sensor id {s.id}")
            self._sensors[s.id] = replace(s)

    def sensor(self, sensor_id: int) -> SimulatedSensor:
        """A copy of sensor ``sensor_id`` as it is now."""
        return replace(self._get(sensor_id))

    def refusal(self, sensor_id: int, uav_x: float, uav_y: float) -> str | None:
        """Why the sensor would not answer a hello from ``(uav_x, uav_y)``; None if it would."""
        s = self._sensors.get(sensor_id)
        if s is None:
            return f"sensor {sensor_id} unknown"
        if not s.alive:
            return f"sensor {sensor_id} dead"
        d = math.hypot(s.x - uav_x, s.y - uav_y)
        if d > self.link_range_m:
            return f"sensor {sensor_id} out of range ({d:.1f} m > {self.link_range_m:.1f} m)"
        return None

    def hello(self, sensor_id: int, uav_x: float, uav_y: float) -> HelloReply | None:
        """The sensor's reply to a hello, or None (see :meth:`refusal` for the reason)."""
        if self.refusal(sensor_id, uav_x, uav_y) is not None:
            return None
        s = self._sensors[sensor_id]
        return HelloReply(sensor_id, s.data_bytes, math.hypot(s.x - uav_x, s.y - uav_y))

    def upload_time(self, sensor_id: int) -> float:
        """Hover time needed to read the sensor: the hello plus its buffer at the link rate."""
        return self.hello_s + self._get(sensor_id).data_bytes / self.link_rate_Bps

    def collect(self, sensor_id: int) -> float:
        """Empty the sensor's buffer; returns the bytes read."""
        s = self._get(sensor_id)
        data, s.data_bytes = s.data_bytes, 0.0
        return data

    def __contains__(self, sensor_id: int) -> bool:
        return sensor_id in self._sensors

    def update(self, sensor: SimulatedSensor) -> None:
        """Set what a sensor holds, where it is and whether it lives; an unknown id joins the
        field (a sensor added to the network at run time)."""
        self._sensors[sensor.id] = replace(sensor, data_bytes=float(sensor.data_bytes), alive=bool(sensor.alive))

    def kill(self, sensor_id: int) -> None:
        """The sensor stops answering hellos."""
        self._get(sensor_id).alive = False

    def _get(self, sensor_id: int) -> SimulatedSensor:
        try:
            return self._sensors[sensor_id]
        except KeyError:
            raise ValueError(f"unknown sensor id {sensor_id}") from None
