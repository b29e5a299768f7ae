"""The campaign a real fleet flies: sortie plans, reads from the ledger, JSON for the store."""

import pytest

from uav_fleet_planner.core.campaign import CampaignSettings
from uav_fleet_planner.core.campaign.live import LedgerRead, LiveCampaign

SETTINGS = CampaignSettings(horizon_s=1000.0, recharge_s=100.0, generations=2, population=4)


def test_sorties_follow_landing_and_recharge_and_survive_json(two_sensors):
    """Sortie 0 reads sensor 2 (about to overflow); its landing + recharge is the next launch; a
    round trip through JSON mid-sortie changes nothing; past the horizon the campaign is over."""
    c = LiveCampaign.start(two_sensors, SETTINGS)
    plan = c.plan_sortie(0.0, plan_id=7, uav_ids=["uav_1"])
    assert plan.plan_id == 7 and plan.visited_sensors == [2] and c.flying
    again = LiveCampaign.from_json(two_sensors, SETTINGS, c.to_json())
    assert again.report() == c.report() and again.to_json() == c.to_json()
    landing = plan.uavs[0].duration_s
    assert again.sortie_done([LedgerRead(2, 50.0, None)], landing) == pytest.approx(landing + 100.0)
    assert again.state.collected[1] == pytest.approx(90_000.0 + 100 * 50.0) and again.state.collected[0] == 0
    assert again.report().sortie == 1 and not again.report().flying
    late = LiveCampaign.from_json(two_sensors, SETTINGS, again.to_json())
    late.plan_sortie(950.0, plan_id=8, uav_ids=["uav_1"])
    late.sortie_done([], 1100.0)
    assert late.finished and late.report().launch_s == float("inf")


def test_reads_count_at_the_ledger_time_with_the_reported_bytes(two_sensors):
    """The same read reported at 20 s or 80 s uploads what the buffer held then (sensor 2 fills
    at 100 B/s); a report of 1000 bytes leaves the rest in the buffer; the planned time plays no part."""
    def after(read):
        c = LiveCampaign.start(two_sensors, SETTINGS)
        c.plan_sortie(0.0, plan_id=0, uav_ids=["uav_1"])
        c.sortie_done([read], 150.0)
        return c.state

    early, late = after(LedgerRead(2, 20.0, None)), after(LedgerRead(2, 80.0, None))
    assert early.collected[1] == pytest.approx(92_000.0) and late.collected[1] == pytest.approx(98_000.0)
    assert early.overflow[1] == late.overflow[1] == 0.0
    partial = after(LedgerRead(2, 20.0, 1000.0))
    assert partial.collected[1] == pytest.approx(1000.0)
    assert partial.overflow[1] == pytest.approx(92_000 - 1000 + 130 * 100 - 100_000)


def test_the_lookahead_says_why_a_sensor_waits(two_sensors):
    """Sensor 1 can wait: it is left out with that reason, not for want of battery."""
    plan = LiveCampaign.start(two_sensors, SETTINGS).plan_sortie(0.0, plan_id=0, uav_ids=["uav_1"])
    assert plan.abandoned[1].startswith("can wait")


def test_a_read_too_late_for_max_age_is_reported_with_why():
    """Sensor 1 may wait 120 s, far less than a sortie cycle: after a sortie that does not read
    it the report counts its violation and says why it could not be kept fresh."""
    from .conftest import make

    scenario = make(sensor_0={"max_age_s": 120})
    c = LiveCampaign.start(scenario, SETTINGS)
    c.plan_sortie(0.0, plan_id=0, uav_ids=["uav_1"])
    c.sortie_done([LedgerRead(2, 50.0, None)], 150.0)
    assert c.report().age_violations == 1 and c.report().sensors_stale == 1
    assert c.stale() == {1: "max_age_s 120 s is shorter than the campaign's sortie cycle (150 s)"}
