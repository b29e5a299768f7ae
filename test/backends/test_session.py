"""VehicleSession without ROS: routes taken or ignored, the stall/hold rule, restarts from a real
mission store, uploads handed over once, on the sim backend (and the MAVLink one where its
"flew on" differs). Times are passed in, so each case says exactly when things happen."""

from __future__ import annotations

import logging
import socket

import pytest

from uav_fleet_planner.backends.base import VehicleBackend
from uav_fleet_planner.backends.sensor_field import SensorField, SimulatedSensor
from uav_fleet_planner.backends.session import VehicleSession
from uav_fleet_planner.backends.sim import SimBackend
from uav_fleet_planner.core.vehicle import FlightRoute, FlightWaypoint, VehicleState
from uav_fleet_planner.mission_store import MissionStore

S = VehicleState
STALL_S, STALL_HOLD_S = 2.0, 5.0
SIZES = {1: 1000.0, 2: 1000.0, 3: 500.0}


def sim() -> SimBackend:
    """10 m/s, a 10 s climb to 30 m; sensors 1 and 2 at the first waypoint (11 s upload each)."""
    field = SensorField([SimulatedSensor(1, 100, 5, 1000), SimulatedSensor(2, 95, 0, 1000),
                         SimulatedSensor(3, 100, 100, 500)], link_range_m=20, link_rate_Bps=100, hello_s=1)
    return SimBackend("uav_1", 0, 0, speed_mps=10, endurance_s=1000, reserve_s=0, takeoff_landing_s=20,
                      sensor_field=field)


def route(plan_id: int, *stops: tuple[int, float, float, tuple[int, ...]]) -> FlightRoute:
    waypoints = tuple(FlightWaypoint(cp, x, y, lat=0.0, lon=0.0, hover_s=0.0, sensor_ids=ids) for cp, x, y, ids in stops)
    return FlightRoute("uav_1", plan_id, waypoints, 0.0, 0.0, 45.0, 7.0, altitude_m=30.0)


FULL = ((7, 100.0, 0.0, (1, 2)), (8, 100.0, 100.0, (3,)))


def session(backend: VehicleBackend | None = None) -> VehicleSession:
    return VehicleSession("uav_1", backend or sim(), SIZES, STALL_S, STALL_HOLD_S, logging.getLogger("session"))


def flying(s: VehicleSession, wall: float = 0.0) -> VehicleSession:
    """``s`` has taken off on the full route at t = 0, at ``wall``."""
    assert s.offer(route(1, *FULL), 0.0, wall, True)
    return s


def test_the_protocol_states_everything_both_backends_implement() -> None:
    from uav_fleet_planner.backends.mavlink import MavlinkBackend

    members = {n for n in vars(VehicleBackend) if not n.startswith("_")}
    assert {"link_ok", "snapshot", "reattach", "hold", "resume", "update_sensor", "confirm_swap"} <= members
    assert "uploads" in VehicleBackend.__annotations__
    for kind in (SimBackend, MavlinkBackend):
        missing = {n for n in members if not hasattr(kind, n)}
        assert not missing, (kind.__name__, missing)
    assert sim().uploads == [] and sim().snapshot()["phase"] == "IDLE"
    assert sim().reattach(None, route(1, *FULL), True, [1], 0.0) is False  # nothing kept: nothing to restore


def test_a_route_waits_for_the_clock_then_takes_off(caplog) -> None:
    caplog.set_level(logging.INFO)
    s = session()
    assert s.offer(route(1, *FULL), 0.0, 0.0, clock_started=False)
    assert s.pending is not None and s.route is None and "held until the clock starts" in caplog.text
    assert s.tick(0.0, 0.1, clock_started=False).status.state is S.IDLE
    tick = s.tick(5.0, 0.2, clock_started=True)
    assert s.started and s.route.plan_id == 1 and s.pending is None
    assert tick.status.state is S.TAKING_OFF and not tick.holding and tick.publish
    assert "taking off: plan 1, 2 waypoints, 3 sensors" in caplog.text


@pytest.mark.parametrize("plan_id", [1, 0, -3])
def test_a_route_not_newer_than_the_current_one_is_ignored(plan_id, caplog) -> None:
    s = flying(session())
    assert not s.offer(route(plan_id, FULL[1]), 1.0, 0.1, True)
    assert s.route.plan_id == 1 and s.pending is None
    assert f"ignored route of plan {plan_id}: plan 1 is current" in caplog.text


def test_an_empty_first_route_keeps_the_vehicle_on_the_ground(caplog) -> None:
    caplog.set_level(logging.INFO)
    s = session()
    assert s.offer(route(1), 0.0, 0.0, True)
    assert not s.started and s.route.plan_id == 1
    assert s.tick(50.0, 0.5, True).status.state is S.IDLE
    assert "plan 1 has nothing for uav_1: staying on the ground" in caplog.text


def test_replans_the_terminal_vehicle_and_the_next_sortie(caplog) -> None:
    """In flight a newer route is a re-plan; an empty one for a landed vehicle is not sent to it;
    one with waypoints for a vehicle that landed at the end of its route is the next sortie."""
    caplog.set_level(logging.INFO)
    s = flying(session())
    assert s.offer(route(2, FULL[1]), 20.0, 0.2, True)
    assert "re-planned: plan 2, 1 waypoints" in caplog.text
    assert s.tick(500.0, 0.3, True).status.state is S.LANDED
    assert s.offer(route(3), 501.0, 0.4, True)
    assert s.route.plan_id == 3 and s.tick(502.0, 0.5, True).status.plan_id == 2  # the vehicle kept plan 2
    assert "plan 3 has nothing for uav_1, which is LANDED: not sent to the vehicle" in caplog.text
    assert s.offer(route(4, FULL[0]), 503.0, 0.6, True)
    assert s.tick(504.0, 0.7, True).status.state is S.TAKING_OFF
    assert "next sortie: plan 4, 1 waypoints, 2 sensors" in caplog.text


def test_a_route_the_backend_refuses_is_not_taken(caplog) -> None:
    class Refusing(SimBackend):
        def load_route(self, route: FlightRoute, now: float) -> None:
            raise ValueError("too many items")

    s = session(Refusing("uav_1", 0, 0, 10, 1000, 0, 20, sim().field))
    s.offer(route(1, *FULL), 0.0, 0.0, True)
    assert s.route is None and not s.started
    assert "backend rejected route of plan 1: too many items" in caplog.text


def _stalled(s: VehicleSession) -> float:
    """Fly to t = 20 (hovering at the first waypoint, wall 0.5 s), then stall: the next tick comes
    at wall 10 s (t = 40). Returns the battery left at t = 20."""
    before = s.tick(20.0, 0.5, True).status
    tick = s.tick(40.0, 10.0, True)
    assert tick.holding and (tick.status.x, tick.status.y, tick.status.battery_s) == (before.x, before.y,
                                                                                      before.battery_s)
    return before.battery_s


# (when a route message is read, wall s; whether the clock runs; ticks every wall second from
# 11 s until; the last one still holding)
HOLD_ENDS = [
    (None, True, 14.0, True),  # no route yet, 4 s into the hold
    (10.5, True, 11.0, False),  # a route read since the stall began
    (0.25, True, 12.0, True),  # read before the stall began: proves nothing
    (None, True, 15.0, False),  # no route, but stall_hold_s has passed
    (10.5, False, 12.0, True),  # the clock stands still: hold on
    (None, False, 30.0, True),
]


@pytest.mark.parametrize("heard, clock_started, until, holding", HOLD_ENDS)
def test_a_stall_holds_the_vehicle_until_a_route_is_read_or_stall_hold_s(heard, clock_started, until, holding,
                                                                           caplog) -> None:
    s = flying(session())
    battery_s = _stalled(s)
    assert "uav_1: stalled for 9.5 s wall; holding until a route message is read" in caplog.text
    if heard is not None:
        s.heard_route(heard)
    ticks = [s.tick(41.0 + i, 11.0 + i, clock_started) for i in range(int(until - 11.0) + 1)]
    assert ticks[-1].holding is holding
    assert all(t.holding for t in ticks[:-1])
    if holding:  # stood still, no drain
        assert ticks[-1].status.battery_s == battery_s
    else:  # the time since the last held tick was flown (hovering: drained)
        assert ticks[-1].status.battery_s == pytest.approx(battery_s - 1.0)


def test_a_newer_route_ends_the_hold_at_once() -> None:
    s = flying(session())
    _stalled(s)
    assert s.offer(route(2, *FULL), 41.0, 10.2, True)
    assert not s.tick(42.0, 10.3, True).holding and s.route.plan_id == 2


def test_no_stall_before_take_off_and_none_for_regular_ticks() -> None:
    s = session()
    assert not s.tick(0.0, 0.0, True).holding and not s.tick(10.0, 30.0, True).holding  # on the ground
    flying(s, wall=30.0)
    assert not any(s.tick(t, 30.0 + t / 10, True).holding for t in range(1, 40))


def test_restarted_sim_carries_on_where_it_stood_holds_and_repeats_no_upload(tmp_path) -> None:
    store = MissionStore(tmp_path / "proxy.sqlite")
    a = flying(session())
    reported = []
    for t in range(1, 40):  # at wp 7 by t = 20: sensor 1 read by 31, sensor 2 being read
        status = a.tick(float(t), t / 10, True).status
        reported += a.uploads(status, float(t))
        a.save(store, 1000.0 + t / 10)
    assert [(u.sensor_id, u.ok, cp) for u, cp in reported] == [(1, True, 7)]
    b = session()
    b.restore(store, 40.0, 500.0, epoch=1000.5)  # the sim stood still: held, however short the down time
    assert (b.route, b.started, b.cp_of) == (a.route, True, {1: 7, 2: 7, 3: 8})
    tick = b.tick(60.0, 500.1, True)
    assert tick.holding and tick.status.x == pytest.approx(status.x) and tick.status.collected == [1]
    b.heard_route(500.2)  # the latched route
    for t in range(61, 120):
        status = b.tick(float(t), 500 + t / 100, True).status
        reported += b.uploads(status, float(t))
    assert [(u.sensor_id, u.ok, cp) for u, cp in reported] == [(1, True, 7), (2, True, 7), (3, True, 8)]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# (seconds the proxy was down, whether it holds after the restart)
FLEW_ON = [(STALL_S + 0.5, True), (STALL_S - 0.5, False)]


@pytest.mark.parametrize("down_s, holding", FLEW_ON)
def test_restarted_over_mavlink_the_vehicle_flew_on_and_holds_only_after_a_stall(down_s, holding, tmp_path,
                                                                                 caplog) -> None:
    """The autopilot flew on while the proxy was down: re-attached (route, reads), it holds
    only when the proxy was down for longer than ``stall_s``. No vehicle answers: the
    backend stays IDLE waiting for a HEARTBEAT, which is all the session's rule needs."""
    from uav_fleet_planner.backends.mavlink import MavlinkBackend

    store = MissionStore(tmp_path / "proxy.sqlite")
    a = flying(session())
    a.outcomes.reported.add((1, True, ""))
    a.save(store, 1000.0)
    backend = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{_free_udp_port()}", connect_timeout_s=0.5)
    try:
        b = session(backend)
        b.restore(store, 10.0, 50.0, epoch=1000.0 + down_s)
        assert b.route == a.route and b.started and backend.uploads is None
        tick = b.tick(11.0, 50.1, True)
        assert tick.holding is holding and tick.publish
        assert tick.status.collected == [1]  # the read it reported before, whatever the vehicle did
        assert ("holding until a route message is read" in caplog.text) is holding
    finally:
        backend.close()


def test_a_swap_confirmation_the_backend_refuses_is_answered_with_its_reason(caplog) -> None:
    ok, message = flying(session()).confirm_swap()
    assert not ok and message == "uav_1 is simulated: it recharges on the dock by itself, no swap to confirm"
    assert "swap confirmation refused: uav_1 is simulated" in caplog.text


def test_restarted_over_mavlink_the_sortie_count_is_kept(tmp_path) -> None:
    """The MAVLink backend's snapshot is its sortie count: a restarted proxy's statuses go on
    counting the sortie it was in."""
    from uav_fleet_planner.backends.mavlink import MavlinkBackend

    store = MissionStore(tmp_path / "proxy.sqlite")
    port = _free_udp_port()
    first = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", connect_timeout_s=0.5)
    try:
        first.sortie = 2
        a = flying(session(first))
        a.save(store, 1000.0)
    finally:
        first.close()
    backend = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", connect_timeout_s=0.5)
    try:
        session(backend).restore(store, 10.0, 50.0, epoch=1000.5)
        assert backend.step(11.0).sortie == 2
    finally:
        backend.close()


def test_link_lost_stops_publishing_and_says_so_once(caplog) -> None:
    from uav_fleet_planner.backends.sim import Faults

    backend = sim()
    backend.faults = Faults(link_lost_at_s=8.0)
    s = flying(session(backend))
    assert s.tick(5.0, 0.1, True).publish
    ticks = [s.tick(t, 0.1 + t / 100, True) for t in (9.0, 10.0, 11.0)]
    assert not any(t.publish for t in ticks)
    assert caplog.text.count("uav_1: link lost at t=9.0 s, publishing stopped") == 1
    assert (ticks[-1].health.link_level, ticks[-1].health.link_message) == ("error", "link lost")


def test_a_status_names_the_plan_the_vehicle_has_not_the_route_being_uploaded(tmp_path) -> None:
    """No vehicle answers: the route is loaded on the MAVLink backend but never verified on
    board, so the statuses name no plan (0), the session's loaded route notwithstanding. The plan
    a vehicle was seen flying is the one named until its backend says otherwise, after a restart
    too."""
    from uav_fleet_planner.backends.mavlink import MavlinkBackend

    backend = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{_free_udp_port()}", connect_timeout_s=0.5)
    try:
        s = flying(session(backend))
        tick = s.tick(1.0, 0.1, True)
        assert s.route.plan_id == 1 and tick.status.plan_id is None and tick.plan_id == 0
    finally:
        backend.close()
    store = MissionStore(tmp_path / "proxy.sqlite")
    a = flying(session())
    assert a.tick(1.0, 0.1, True).plan_id == 1  # the sim flies it as soon as it is loaded
    a.save(store, 1000.0)
    backend = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{_free_udp_port()}", connect_timeout_s=0.5)
    try:
        b = session(backend)
        b.restore(store, 10.0, 50.0, epoch=1000.5)
        tick = b.tick(11.0, 50.1, True)
        assert tick.status.plan_id is None and tick.plan_id == 1  # not re-attached yet: the plan it had
    finally:
        backend.close()


# (fault, when the tick comes: t, wall; the node's level and the start of its message; the link's)
HEALTH = [
    (None, 5.0, 0.1, "ok", "TAKING_OFF, plan 1, battery", "ok", "link up"),
    ("fail_at_s", 12.0, 0.2, "error", "FAILED (", "ok", "link up"),
    (None, 40.0, 10.0, "warn", "TAKING_OFF, plan 1, battery", "ok", "link up"),  # a stall: held where it was
]


@pytest.mark.parametrize("fault, t, wall, level, message, link_level, link_message", HEALTH)
def test_each_tick_words_the_nodes_and_the_links_health(fault, t, wall, level, message, link_level,
                                                        link_message) -> None:
    from uav_fleet_planner.backends.sim import Faults

    backend = sim()
    if fault:
        backend.faults = Faults(**{fault: 10.0})
    s = flying(session(backend))
    s.tick(4.0, 0.05, True)
    health = s.tick(t, wall, True).health
    assert (health.level, health.link_level, health.link_message) == (level, link_level, link_message)
    assert health.message.startswith(message), health.message
    assert health.message.endswith(", holding after a stall") is (level == "warn")


def test_stall_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="stall_s > 0"):
        VehicleSession("uav_1", sim(), SIZES, 0.0, 1.0, logging.getLogger("session"))
