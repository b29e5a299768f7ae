"""Shared helpers: free loopback ports, a small route, emulator/link/backend factories."""

from __future__ import annotations

import socket
import time

import pymap3d
import pytest

from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint
from uav_fleet_planner.testing.emulator import EmulatorConfig, VehicleEmulator
from uav_fleet_planner.mavlink.link import MavLink

HOME = (-35.363261, 149.165230)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_route(points=((40.0, 0.0), (40.0, 30.0), (0.0, 30.0)), hover_s=3.0, plan_id=1,
               first_cp=0, first_sensor=100, altitude_m=20.0) -> FlightRoute:
    """A route around the dock at local (0, 0) = HOME; waypoint i reads one sensor."""
    wps = []
    for i, (x, y) in enumerate(points):
        lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, HOME[0], HOME[1], 0.0)
        wps.append(FlightWaypoint(first_cp + i, x, y, float(lat), float(lon), hover_s, (first_sensor + i,)))
    return FlightRoute("uav_1", plan_id, tuple(wps), 0.0, 0.0, HOME[0], HOME[1], altitude_m)


def wait_until(cond, timeout: float, period: float = 0.02):
    """Poll ``cond()`` until truthy (returned) or ``timeout`` s (returns the last value)."""
    deadline = time.monotonic() + timeout
    while True:
        v = cond()
        if v or time.monotonic() > deadline:
            return v
        time.sleep(period)


@pytest.fixture
def port() -> int:
    return free_udp_port()


@pytest.fixture
def vehicle(request):
    """Factory: ``vehicle(port, **EmulatorConfig fields)`` starts an emulator sending to ``port``."""
    started = []

    def make(port: int, **kw) -> VehicleEmulator:
        kw.setdefault("home_lat", HOME[0])
        kw.setdefault("home_lon", HOME[1])
        emu = VehicleEmulator(EmulatorConfig(f"udpout:127.0.0.1:{port}", **kw)).start()
        started.append(emu)
        return emu

    yield make
    for emu in started:
        emu.stop()


@pytest.fixture
def gcs(request):
    """Factory: ``gcs(port, **MavLink kwargs)`` listens on ``udpin:127.0.0.1:port``."""
    links = []

    def make(port: int, **kw) -> MavLink:
        link = MavLink(f"udpin:127.0.0.1:{port}", **kw)
        links.append(link)
        return link

    yield make
    for link in links:
        link.close()


@pytest.fixture
def backend():
    """Factory: ``backend(port, **MavlinkBackend kwargs)`` listens on ``udpin:127.0.0.1:port``
    (``heartbeat_timeout_s`` 2.5 unless given)."""
    made = []

    def make(port: int, **kw) -> MavlinkBackend:
        kw.setdefault("heartbeat_timeout_s", 2.5)
        b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", **kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()


@pytest.fixture
def route():
    """The :func:`make_route` factory."""
    return make_route


@pytest.fixture
def until():
    """The :func:`wait_until` helper."""
    return wait_until
