"""Fleet size: the scenario's fleet cut or grown to ``k`` UAVs, and the smallest that loses nothing.

UAVs beyond the scenario's are copies of its last UAV that start on the dock (``uav_<i>``).
A fleet *loses nothing* when no byte overflows after its first sortie's window (one battery
after the first launch): a buffer already full at the start loses data before any UAV can
arrive, whatever the fleet.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

from ..scenario import Scenario
from .run import CampaignResult, run_campaign
from .sortie import Router
from .settings import CampaignSettings, Method


def fleet_of(scenario: Scenario, k: int) -> Scenario:
    """``scenario`` with its first ``k`` UAVs, grown by copies of the last one on the dock."""
    if k < 1:
        raise ValueError(f"fleet size must be >= 1 (got {k})")
    last = scenario.uavs[-1]
    ids = {u.id for u in scenario.uavs}
    extra, i = [], len(scenario.uavs)
    while len(scenario.uavs) + len(extra) < k:
        i += 1
        if f"uav_{i}" not in ids:
            extra.append(replace(last, id=f"uav_{i}", start_x=scenario.dock_x, start_y=scenario.dock_y))
    return replace(scenario, uavs=(scenario.uavs + tuple(extra))[:k])


def loses_nothing(result: CampaignResult) -> bool:
    """No byte lost to overflow after the first sortie's window."""
    return result.metrics.bytes_lost_after_first == 0


def smallest_fleet(scenario: Scenario, settings: CampaignSettings, method: Method, max_uavs: int,
                   progress: Callable[[int], None] | None = None, router: Router | None = None) -> int | None:
    """The fewest UAVs (up to ``max_uavs``) whose campaign loses nothing, searched from the
    scenario's fleet size down or up; None when even ``max_uavs`` lose data."""
    runs: dict[int, bool] = {}

    def ok(k: int) -> bool:
        if k not in runs:
            runs[k] = loses_nothing(run_campaign(fleet_of(scenario, k), settings, method, router=router))
            if progress is not None:
                progress(k)
        return runs[k]

    k = min(len(scenario.uavs), max_uavs)
    if ok(k):
        while k > 1 and ok(k - 1):
            k -= 1
        return k
    while k < max_uavs:
        k += 1
        if ok(k):
            return k
    return None
