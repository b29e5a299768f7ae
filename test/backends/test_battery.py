"""BatteryEstimate: stated capacity until the drain is seen, then the observed drain."""

import pytest

from uav_fleet_planner.backends.battery import BatteryEstimate


def test_stated_capacity_until_enough_drain_seen():
    """Before ``min_span_s`` of samples the seconds left are pct x the stated capacity."""
    b = BatteryEstimate(360.0, window_s=120.0, min_span_s=60.0)
    assert b.seconds_left(90.0) == pytest.approx(324.0)
    for t in range(0, 50, 5):
        b.add(100.0 + t, 90.0 - 0.25 * t)
    assert b.drain_pct_per_s() is None and b.seconds_left(80.0) == pytest.approx(288.0)


def test_observed_drain_replaces_the_stated_capacity():
    """Integer percentages draining 0.25 %/s give about pct / 0.25 seconds left."""
    b = BatteryEstimate(3600.0, window_s=120.0, min_span_s=60.0)
    for t in range(0, 121, 2):
        b.add(50.0 + t, float(round(95.0 - 0.25 * t)))
    assert b.drain_pct_per_s() == pytest.approx(0.25, rel=0.05)
    assert b.seconds_left(65.0) == pytest.approx(260.0, rel=0.05)


def test_window_forgets_old_samples_and_ignores_time_going_back():
    b = BatteryEstimate(360.0, window_s=60.0, min_span_s=30.0)
    for t in range(0, 61, 5):
        b.add(float(t), 100.0 - 1.0 * t)  # a steep start
    for t in range(65, 200, 5):
        b.add(float(t), 40.0 - 0.1 * (t - 60))
    b.add(10.0, 0.0)  # out of order: ignored
    assert b.drain_pct_per_s() == pytest.approx(0.1, rel=0.01)


def test_capacity_must_be_positive():
    with pytest.raises(ValueError, match="battery capacity must be > 0 s"):
        BatteryEstimate(0.0)
