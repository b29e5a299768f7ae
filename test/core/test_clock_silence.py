"""ClockSilence: the /clock warning counts spinning time only, not time blocked in a callback."""

from __future__ import annotations

import pytest

from uav_fleet_planner.core.clock_silence import ClockSilence


def _ticks(silence: ClockSilence, times: list[float], heard_from: float = float("inf")) -> list[float]:
    """The times at which ``silence`` says to warn, ticking at ``times`` (a clock heard from ``heard_from``)."""
    return [t for t in times if silence.tick(t, t >= heard_from)]


def test_warns_once_after_wait_s_of_spinning_without_a_clock() -> None:
    silence = ClockSilence(wait_s=5.0, period_s=0.25)
    assert _ticks(silence, [i * 0.25 for i in range(60)]) == [5.0]
    assert silence.over and not silence.tick(100.0, False)


def test_time_blocked_in_a_first_plan_does_not_count() -> None:
    """Blocked 30 s (one late tick), then the queued clock message is taken: no warning."""
    silence = ClockSilence(wait_s=5.0, period_s=0.25)
    times = [0.25, 30.0, 30.25, 30.5]
    assert _ticks(silence, times, heard_from=30.25) == []
    assert silence.over and silence.spun_s == pytest.approx(0.25)


def test_blocked_then_still_no_clock_warns_after_wait_s_of_spinning() -> None:
    silence = ClockSilence(wait_s=5.0, period_s=0.25)
    times = [0.25, 30.0] + [30.0 + i * 0.25 for i in range(1, 40)]
    assert _ticks(silence, times) == [34.75]  # 0.25 before the block + one period for it + 4.5 s


def test_a_clock_heard_ends_the_watch() -> None:
    silence = ClockSilence(wait_s=1.0, period_s=0.5)
    assert _ticks(silence, [0.5, 1.0, 1.5, 2.0, 9.0], heard_from=1.0) == [] and silence.over


@pytest.mark.parametrize("wait_s, period_s", [(0.0, 0.1), (1.0, 0.0), (1.0, 2.0), (float("nan"), 0.1)])
def test_bad_settings_are_refused(wait_s: float, period_s: float) -> None:
    with pytest.raises(ValueError):
        ClockSilence(wait_s, period_s)
