"""Drop-out detection: silence, FAILED/LOST, not enough battery; each reported once."""

from __future__ import annotations

import math

import pytest

from uav_fleet_planner.core.vehicle import VehicleState as S
from uav_fleet_planner.core.mission.dropout import Dropout, DropoutDetector, LinkQuality, remaining_route_need


def test_silence_is_a_dropout_reported_once():
    det = DropoutDetector(status_timeout_s=5.0)
    det.observe("a", S.EN_ROUTE, 900, 10.0, None)
    det.observe("b", S.EN_ROUTE, 900, 10.0, None)
    assert det.check(14.0) == []
    det.observe("b", S.EN_ROUTE, 899, 14.0, None)
    assert det.check(15.0) == []  # exactly the timeout is not beyond it
    assert det.check(16.0) == [Dropout("a", "status silent for 6.0 s")]
    assert det.check(30.0) == [Dropout("b", "status silent for 16.0 s")]
    assert det.check(40.0) == [] and det.dropped == {"a", "b"}
    det.observe("a", S.EN_ROUTE, 800, 41.0, None)  # back, but already dropped
    assert det.check(60.0) == []


def test_failed_and_lost_are_dropouts_landed_is_not():
    det = DropoutDetector(5.0)
    det.observe("a", S.FAILED, 500, 1.0, None, detail="motor failure")
    det.observe("b", int(S.LOST), 500, 1.0, None)
    det.observe("c", S.LANDED, 50, 1.0, None)
    det.observe("d", S.IDLE, 1000, 1.0, None)
    assert det.check(2.0) == [Dropout("a", "reported FAILED: motor failure"), Dropout("b", "reported LOST")]
    assert det.check(100.0) == [Dropout("d", "status silent for 99.0 s")]  # c landed and quiet


def test_battery_below_route_need_is_short_not_dropped():
    """A battery short of the route is reported (as short) at every check while it lasts; the UAV stays in."""
    det = DropoutDetector(5.0)
    det.observe("a", S.COLLECTING, 300, 0.0, 420)
    det.observe("b", S.EN_ROUTE, 420, 0.0, 420)
    det.observe("c", S.RETURNING, 10, 0.0, None)
    short_a = Dropout("a", "battery 300 s below the 420 s the rest of its route needs", short=True)
    assert det.check(1.0) == [short_a] and det.dropped == set()
    det.observe("b", S.EN_ROUTE, 419, 1.0, 420)
    det.observe("b", S.EN_ROUTE, 500, 0.5, 420)  # older than the latest: ignored
    assert [(d.uav_id, d.short) for d in det.check(1.5)] == [("a", True), ("b", True)]
    det.observe("a", S.COLLECTING, 300, 2.0, 250)  # a shorter route came
    assert [d.uav_id for d in det.check(2.5)] == ["b"]


def test_remaining_route_need():
    # (0,0) -> (30,40) 50 m, hover 20 -> (30,0) 40 m, hover 5 -> dock (0,0) 30 m; 120 m at 10 m/s
    need = remaining_route_need(0, 0, [(30, 40, 20), (30, 0, 5)], (0, 0), 10, landing_s=15, reserve_s=60)
    assert need == pytest.approx(12 + 25 + 15 + 60)
    assert remaining_route_need(3, 4, [], (0, 0), 1, 0, 0) == pytest.approx(5)
    assert remaining_route_need(0, 0, [(1, 1, 0)], (1, 1), 2, 0, 0) == pytest.approx(math.sqrt(2) / 2)


def test_remaining_route_need_while_hovering_counts_none_of_the_current_hover():
    left = [(30, 40, 20), (30, 0, 5)]
    full = remaining_route_need(0, 0, left, (0, 0), 10, landing_s=15, reserve_s=60)
    assert remaining_route_need(0, 0, left, (0, 0), 10, 15, 60, hovering=True) == pytest.approx(full - 20)


def test_a_uav_that_never_reports_drops_out_after_the_startup_timeout():
    """An expected UAV with no status at all drops out once the start-up timeout has passed, once."""
    det = DropoutDetector(3.0, startup_timeout_s=10.0, expected=["a", "b", "c"], started=100.0, landed=["c"])
    det.observe("a", S.EN_ROUTE, 500.0, 108.0, None)
    assert det.check(109.0) == [] and det.silent() == ["b"]
    det.observe("a", S.EN_ROUTE, 500.0, 110.0, None)
    assert det.check(110.5) == [Dropout("b", "never reported in 10.5 s")]
    assert det.check(200.0) == [Dropout("a", "status silent for 90.0 s")]
    assert det.check(300.0) == []


def test_uavs_dropped_before_a_restart_are_not_dropped_again():
    det = DropoutDetector(3.0, startup_timeout_s=1.0, expected=["a"], dropped=["a"])
    det.observe("a", S.FAILED, 0.0, 0.5, None)
    assert det.check(50.0) == [] and det.dropped == {"a"}


def test_link_quality_is_the_rate_and_longest_gap_over_the_window():
    """Arrivals older than the window stop counting; the silence since the last one is a gap."""
    links = LinkQuality(window_s=10.0)
    assert links.quality("a", 5.0) == (0.0, 0.0)
    for t in (0.0, 1.0, 2.0, 6.0, 7.0):
        links.heard("a", t)
    assert links.quality("a", 8.0) == (pytest.approx(0.5), pytest.approx(4.0))
    rate, gap = links.quality("a", 15.0)  # 0.0 and 1.0 left the window; 2.0 is kept as the one before it
    assert rate == pytest.approx(0.3) and gap == pytest.approx(8.0)


def test_a_uav_whose_every_status_is_refused_says_so_in_its_reason():
    det = DropoutDetector(3.0, startup_timeout_s=20.0, expected=["a", "b"], started=0.0)
    det.refused("a", "status of a: unknown state 9", 1.0)
    det.refused("a", "status of a: unknown state 9", 15.0)
    assert det.check(20.0) == []
    assert det.check(20.1) == [Dropout("a", "every status refused for 20.1 s: status of a: unknown state 9"),
                               Dropout("b", "never reported in 20.1 s")]
    det = DropoutDetector(3.0)
    det.observe("a", S.EN_ROUTE, 100, 10.0, None)
    det.refused("a", "status for 'b' on a's topic", 11.0)
    det.observe("a", S.EN_ROUTE, 99, 12.0, None)  # a status used again: the refusals are over
    assert det.check(15.5) == [Dropout("a", "status silent for 3.5 s")]
    det = DropoutDetector(3.0)
    det.observe("a", S.EN_ROUTE, 100, 10.0, None)
    det.refused("a", "status for 'b' on a's topic", 11.0)
    assert det.check(13.5) == [Dropout("a", "every status refused for 3.5 s: status for 'b' on a's topic")]
