"""MavlinkBackend's turnaround after a sortie, against the emulator over loopback UDP: ready again
on a charged battery, a swap (the emulator stopped and started again: a new boot after a silent
link) or the operator's confirmation; not ready in time -> FAILED with the reason."""

from __future__ import annotations

import time

import pytest

from uav_fleet_planner.core.vehicle import VehicleState as S

FAST = dict(time_scale=15.0, speed_mps=10.0, climb_mps=5.0, descent_mps=5.0, battery_drain_pct_s=0.5)
DONE = {S.LANDED, S.FAILED, S.LOST}


def step_until(b, cond, timeout):
    """Step ``b`` until ``cond(status)`` (at most ``timeout`` s); every status seen."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        seen.append(b.step(time.monotonic()))
        if cond(seen[-1]):
            break
        time.sleep(0.02)
    return seen


def first_sortie(b, route):
    b.load_route(route(hover_s=3.0), 0.0)
    b.start(0.0)
    last = step_until(b, lambda st: st.state in DONE, 40)[-1]
    assert last.state == S.LANDED and sorted(last.collected) == [100, 101, 102], last
    return last


def next_sortie(b, route, plan_id=2):
    """Give the landed vehicle its next sortie; the statuses until it has landed again."""
    b.load_route(route(plan_id=plan_id, hover_s=3.0), 0.0)
    b.start(0.0)
    return step_until(b, lambda st: st.state in DONE, 60)


def test_charged_battery_ends_the_turnaround(port, vehicle, backend, route):
    b = backend(port, turnaround_battery_pct=90.0)
    emu = vehicle(port, charge_pct_s=0.0, **FAST)
    landed = first_sortie(b, route)
    assert landed.battery_pct < 90 and landed.sortie == 0
    on_dock = step_until(b, lambda st: "turnaround" in st.detail, 5)[-1]
    assert on_dock.state == S.LANDED and "below 90 %" in on_dock.detail, on_dock.detail
    b.load_route(route(plan_id=2, hover_s=3.0), 0.0)
    b.start(0.0)
    waiting = step_until(b, lambda st: st.plan_id == 2, 5)[-1]
    # the next sortie's: on the ground with a route to fly, nothing read of it yet
    assert waiting.state == S.IDLE and waiting.sortie == 1 and not waiting.collected and not waiting.missed
    assert waiting.detail.startswith("turnaround: battery") and emu.armed is False
    held = step_until(b, lambda st: st.state != S.IDLE, 0.5)  # half a second with a low battery:
    assert all(s.state == S.IDLE for s in held) and not emu.armed  # it stays on the ground
    emu.cfg.charge_pct_s = 2.0  # on the charging pad (15x time scale: ~30 %/s)
    seen = step_until(b, lambda st: st.state in DONE, 60)
    assert seen[-1].state == S.LANDED and sorted(seen[-1].collected) == [100, 101, 102], seen[-1]
    assert any(s.state == S.EN_ROUTE for s in seen) and seen[-1].plan_id == 2 and seen[-1].sortie == 1
    assert emu.received["MISSION_COUNT"] == 2  # the second mission went up (and was flown, above)


def test_swap_a_new_boot_ends_the_turnaround(port, vehicle, backend, route):
    b = backend(port, turnaround_battery_pct=99.0)
    emu = vehicle(port, **FAST)
    first_sortie(b, route)
    emu.stop()  # the battery comes out: the autopilot is off ...
    away = step_until(b, lambda st: "no HEARTBEAT" in st.detail, 10)[-1]
    assert away.state == S.LANDED and "battery swap" in away.detail  # not LOST: it is on the dock
    fresh = vehicle(port, **FAST)  # ... and boots again with a fresh one
    assert fresh is not emu
    back = step_until(b, lambda st: "ready" in st.detail, 15)[-1]
    assert back.state == S.LANDED and "swapped" in back.detail, back.detail
    seen = next_sortie(b, route)
    assert seen[-1].state == S.LANDED and sorted(seen[-1].collected) == [100, 101, 102], seen[-1]
    assert fresh.reached and fresh.received.get("MISSION_COUNT", 0) >= 1  # flown by the new boot


def test_operator_confirmation_ends_the_turnaround(port, vehicle, backend, route):
    b = backend(port, turnaround_battery_pct=99.0)
    vehicle(port, **FAST)
    with pytest.raises(ValueError, match="not on the dock after a sortie"):
        b.confirm_swap()
    first_sortie(b, route)
    b.load_route(route(plan_id=2, hover_s=3.0), 0.0)
    b.start(0.0)
    assert step_until(b, lambda st: st.plan_id == 2, 5)[-1].state == S.IDLE
    assert b.confirm_swap() == "uav_1: battery swap confirmed"
    seen = step_until(b, lambda st: st.state in DONE, 60)
    assert seen[-1].state == S.LANDED and sorted(seen[-1].collected) == [100, 101, 102], seen[-1]


def test_not_ready_in_time_fails_with_the_reason(port, vehicle, backend, route):
    b = backend(port, turnaround_battery_pct=99.0, turnaround_timeout_s=1.0)
    emu = vehicle(port, **FAST)
    first_sortie(b, route)
    seen = next_sortie(b, route)
    last = seen[-1]
    assert last.state == S.FAILED and last.plan_id == 2, last
    assert last.detail.startswith("not ready after turnaround: battery") and last.detail.endswith("(waited 1 s)")
    # the next sortie's sensors are missed for that reason; the vehicle never took off again
    assert sorted(last.missed) == [100, 101, 102] and set(last.missed.values()) == {last.detail}
    assert not last.collected and not emu.armed


@pytest.mark.parametrize("waiting", [False, True], ids=["landed", "waiting for the turnaround"])
def test_restarted_on_the_dock_the_vehicle_stays_there_until_its_turnaround(port, vehicle, backend, route, waiting):
    """A proxy restarted after a landing does not fly the sortie again: its new backend, given the
    kept snapshot, route and reads, reports LANDED with nothing uploaded; restarted while the next
    sortie waited for its turnaround, it waits again and flies it once ready."""
    b = backend(port, turnaround_battery_pct=99.0)
    emu = vehicle(port, **FAST)
    landed = first_sortie(b, route)
    r = route()
    if waiting:
        r = route(plan_id=2, hover_s=3.0)
        b.load_route(r, 0.0)
        b.start(0.0)
        assert step_until(b, lambda st: st.plan_id == 2, 5)[-1].state == S.IDLE
    snapshot, read = b.snapshot(), ([] if waiting else landed.collected)
    b.close()
    uploads = emu.received["MISSION_COUNT"]
    again = backend(port, turnaround_battery_pct=99.0)
    assert again.reattach(snapshot, r, True, read, 0.0) is False
    st = step_until(again, lambda st: "turnaround" in st.detail, 10)[-1]
    assert st.state == (S.IDLE if waiting else S.LANDED) and st.sortie == snapshot["sortie"], st
    assert sorted(st.collected) == ([] if waiting else [100, 101, 102]) and not st.missed
    held = step_until(again, lambda st: st.state not in (S.IDLE, S.LANDED), 0.5)
    assert all(s.state in (S.IDLE, S.LANDED) for s in held) and not emu.armed  # not flown again
    assert emu.received["MISSION_COUNT"] == uploads
    assert again.confirm_swap() == "uav_1: battery swap confirmed"
    seen = step_until(again, lambda st: st.state in DONE, 60) if waiting else next_sortie(again, route)
    assert seen[-1].state == S.LANDED and (seen[-1].plan_id, seen[-1].sortie) == (2, 1), seen[-1]
    assert sorted(seen[-1].collected) == [100, 101, 102]


def test_a_link_dropout_on_the_dock_is_no_swap(port, vehicle, backend, route):
    """The link drops out on the dock (every packet lost) and comes back, the vehicle never
    rebooted: its streams are asked for again, its boot time goes on, and it is no swap."""
    b = backend(port, turnaround_battery_pct=99.0, turnaround_timeout_s=2.0)
    emu = vehicle(port, **FAST)
    first_sortie(b, route)
    emu.cfg.drop_rate = 1.0
    assert "no HEARTBEAT" in step_until(b, lambda st: "no HEARTBEAT" in st.detail, 10)[-1].detail
    asked = emu.received["COMMAND_LONG"]
    emu.cfg.drop_rate = 0.0
    step_until(b, lambda st: emu.received["COMMAND_LONG"] >= asked + 4, 10)
    assert emu.received["COMMAND_LONG"] >= asked + 4  # its streams asked for again
    seen = next_sortie(b, route)
    assert seen[-1].state == S.FAILED and "no new boot (a swap) seen" in seen[-1].detail, seen[-1]
    assert not any("swapped" in s.detail for s in seen) and not emu.armed
