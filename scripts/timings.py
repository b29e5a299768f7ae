"""Print the wall-clock figures that the tests leave out (they assert behaviour, never durations).

- the search: the wall time of ``solve`` under ``time_limit`` 1 s and under ``MaxRuntime(0.5)``
  (n = 150, q = 4; kernels loaded first);
- MAVLink over loopback UDP against the emulator: time from the vehicle's last HEARTBEAT to the
  backend's LOST (``heartbeat_timeout_s`` 1.5), a 10-item mission upload with 20 % packet drop
  both ways, and an upload to nobody (timeout 0.1 s, 2 resends).

``scripts/replan_latency.py`` measures the re-plan latency (the node graph's, at scale). Run from the repository
root: ``scripts/loopback.sh python scripts/timings.py`` (figures depend on the machine's load).
"""

from __future__ import annotations

import socket
import time

import numpy as np
import pymap3d

from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.core.problem import Problem
from uav_fleet_planner.core.search import solve, warm_up
from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.core.stop import MaxRuntime
from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint, VehicleState
from uav_fleet_planner.testing.emulator import EmulatorConfig, VehicleEmulator
from uav_fleet_planner.mavlink.link import MavLink
from uav_fleet_planner.mavlink.mission import build_mission
from uav_fleet_planner.mavlink.protocol import MissionUploadError, upload_mission

HOME = (-35.363261, 149.165230)


def search_figures() -> None:
    rng = np.random.default_rng(6)
    centres = rng.uniform(300, 3100, (5, 2))
    xy = centres[rng.integers(0, 5, 150)] + rng.normal(0, 250, (150, 2))
    problem = Problem(xy=xy, prize=rng.integers(1, 6, 150), service=rng.uniform(40, 80, 150),
                      start_xy=np.tile([0.0, 0.0], (4, 1)), end_xy=[3400.0, 3400.0], speed=10.0,
                      budget=1800.0, fixed_time=30.0, name="clustered")
    warm_up()
    r = solve(problem, SearchSettings(generations=10**6, time_limit=1.0))
    print(f"solve, time_limit 1.0 s: {r.wall_time:.3f} s wall, {r.generations} generations")
    r = solve(problem, SearchSettings(algorithm="paper", generations=10**6), stop=MaxRuntime(0.5))
    print(f"solve (paper), MaxRuntime(0.5): {r.wall_time:.3f} s wall, {r.generations} generations")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def route(n: int, hover_s: float) -> FlightRoute:
    wps = []
    for i in range(n):
        lat, lon, _ = pymap3d.enu2geodetic(10.0 * (i + 1), 5.0 * (i + 1), 0.0, HOME[0], HOME[1], 0.0)
        wps.append(FlightWaypoint(i, 10.0 * (i + 1), 5.0 * (i + 1), float(lat), float(lon), hover_s, (100 + i,)))
    return FlightRoute("uav_1", 1, tuple(wps), 0.0, 0.0, HOME[0], HOME[1], 20.0)


def emulator(port: int, **kw) -> VehicleEmulator:
    return VehicleEmulator(EmulatorConfig(f"udpout:127.0.0.1:{port}", home_lat=HOME[0], home_lon=HOME[1],
                                          **kw)).start()


def mavlink_figures() -> None:
    port = free_udp_port()
    b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", heartbeat_timeout_s=1.5)
    emu = emulator(port, time_scale=15.0, speed_mps=10.0, climb_mps=5.0, descent_mps=5.0)
    try:
        b.load_route(route(3, 30.0), 0.0)
        b.start(0.0)
        deadline = time.monotonic() + 30
        while b.step(time.monotonic()).state != VehicleState.COLLECTING and time.monotonic() < deadline:
            time.sleep(0.02)
        last_heartbeat = b.link.telemetry().heartbeat_time
        emu.stop()
        while b.step(time.monotonic()).state != VehicleState.LOST and time.monotonic() < deadline + 10:
            time.sleep(0.01)
        print(f"MAVLink backend: LOST {time.monotonic() - last_heartbeat:.2f} s after the last HEARTBEAT "
              "(heartbeat_timeout_s 1.5)")
    finally:
        b.close()
    port = free_udp_port()
    link, emu = MavLink(f"udpin:127.0.0.1:{port}"), emulator(port, drop_rate=0.2, seed=7)
    try:
        link.wait_heartbeat(10)
        items = build_mission(route(8, 3.0)).items
        started = time.monotonic()
        resends = upload_mission(link, items)
        print(f"mission upload, {len(items)} items, 20 % drop both ways: {time.monotonic() - started:.2f} s, "
              f"{resends} resends")
    finally:
        emu.stop()
        link.close()
    link = MavLink(f"udpin:127.0.0.1:{free_udp_port()}")
    try:
        started = time.monotonic()
        try:
            upload_mission(link, build_mission(route(3, 3.0)).items, timeout=0.1, retries=2)
        except MissionUploadError as exc:
            print(f"upload to nobody (timeout 0.1 s, 2 resends): {exc} after {time.monotonic() - started:.2f} s")
    finally:
        link.close()


if __name__ == "__main__":
    search_figures()
    mavlink_figures()
