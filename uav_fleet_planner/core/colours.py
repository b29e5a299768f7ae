"""One colour per UAV, the same in every figure and on the operator page.

A UAV's colour is fixed by its place in the scenario's UAV list, so its route, start marker,
flown track, legend entry and convergence curve share it whatever plan (or re-plan) is drawn.
"""

from __future__ import annotations

from typing import Sequence

#: The palette, in scenario order (matplotlib's tab10 without its grey, which marks "none").
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")


def uav_colours(uav_ids: Sequence[str]) -> dict[str, str]:
    """UAV id -> its colour, ``uav_ids`` in the scenario's order (cycling past the palette)."""
    return {uav_id: PALETTE[k % len(PALETTE)] for k, uav_id in enumerate(uav_ids)}
