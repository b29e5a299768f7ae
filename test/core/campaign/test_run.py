"""Campaign runs: recharge, horizon, accounting, determinism."""

import pytest

from uav_fleet_planner.core.campaign import CampaignSettings, Method, run_campaign


#: The methods that need nothing beyond the core.
CORE_METHODS = [m for m in Method if m is not Method.PYVRP]


def settings(**kw):
    return CampaignSettings(**{"horizon_s": 2000.0, "recharge_s": 100.0, "generations": 2, "population": 4, **kw})


def test_recharge_delays_the_next_sortie(two_sensors):
    """Each sortie launches ``recharge_s`` after the previous one's landing; a longer recharge
    means fewer sorties in the horizon."""
    short = run_campaign(two_sensors, settings(), Method.LOOKAHEAD)
    for before, after in zip(short.sorties, short.sorties[1:]):
        assert after.launch_s == pytest.approx(before.landing_s + 100.0)
    long = run_campaign(two_sensors, settings(recharge_s=600.0), Method.LOOKAHEAD)
    assert long.sorties[1].launch_s == pytest.approx(long.sorties[0].landing_s + 600.0)
    assert len(long.sorties) < len(short.sorties)


def test_bytes_are_conserved(two_sensors):
    """Initial data + production = collected + lost + still in the buffers, for every method."""
    for method in CORE_METHODS:
        r = run_campaign(two_sensors, settings(), method)
        start = sum(s.data_bytes for s in two_sensors.sensors)
        produced = (1 + 100) * 2000.0
        left = float(r.final.level.sum())
        assert r.metrics.bytes_collected + r.metrics.bytes_lost + left == pytest.approx(start + produced)
        assert r.metrics.sorties == len(r.sorties) >= 2


def test_same_seed_same_campaign(two_sensors):
    """Two runs with one seed fly the same sorties."""
    a, b = (run_campaign(two_sensors, settings(), Method.MYOPIC) for _ in range(2))
    assert [s.plan.visited_sensors for s in a.sorties] == [s.plan.visited_sensors for s in b.sorties]
    assert a.metrics == b.metrics


def test_settings_name_the_bad_field():
    """A bad setting raises ValueError naming it."""
    with pytest.raises(ValueError, match="recharge_s"):
        CampaignSettings(recharge_s=-1.0)
    with pytest.raises(ValueError, match="lookahead_sorties"):
        CampaignSettings(lookahead_sorties=0)


def test_each_read_uploads_the_buffer_at_its_planned_time(two_sensors):
    """Replaying a sortie's planned reads: each uploads what its buffer held at that time, and the
    plan's hover there is the hello plus those bytes at the link rate."""
    r = run_campaign(two_sensors, settings(horizon_s=300.0), Method.LOOKAHEAD)
    first = r.sorties[0]
    (read,) = first.reads
    assert read.bytes == pytest.approx(min(90_000 + 100 * read.time_s, 100_000))
    (stop,) = first.plan.uavs[0].stops
    assert stop.departure_s - stop.arrival_s == pytest.approx(2.0 + read.bytes / 1000.0)
    assert read.time_s == pytest.approx(stop.arrival_s + 2.0)
    assert r.final.collected[1] >= read.bytes
