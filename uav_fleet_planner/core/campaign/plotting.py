"""Campaign figures on a matplotlib ``ax``: buffer levels over time, bytes lost, a sortie's routes."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.axes import Axes

from ..plotting import plot_routes
from .run import CampaignResult


def plot_buffer_levels(ax: Axes, result: CampaignResult) -> Axes:
    """Heat map of every sensor's buffer level (share of its capacity) over time; dead = grey,
    sortie launches as ticks on top."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"].with_extremes(bad="lightgrey")
    hours = result.sample_times_s / 3600.0
    image = ax.imshow(np.ma.masked_invalid(result.sample_fill.T), aspect="auto", origin="lower", cmap=cmap,
                      vmin=0.0, vmax=1.0, interpolation="nearest",
                      extent=(hours[0], hours[-1] if len(hours) > 1 else 1.0, 0.5, result.sample_fill.shape[1] + 0.5))
    for s in result.sorties:
        ax.axvline(s.launch_s / 3600.0, color="w", lw=0.4, alpha=0.6)
    ax.figure.colorbar(image, ax=ax, label="buffer level / capacity")
    ax.set_xlabel("time (h)")
    ax.set_ylabel("sensor (scenario order)")
    ax.set_title(f"Buffer levels, {result.method.value} ({len(result.scenario.uavs)} UAVs)")
    return ax


def plot_bytes_lost(ax: Axes, results: Sequence[CampaignResult]) -> Axes:
    """Bytes lost to overflow so far, over time, one line per campaign."""
    for k, r in enumerate(results):
        ax.step(r.sample_times_s / 3600.0, r.sample_lost / 1e6, where="post", color=f"C{k}",
                label=f"{r.method.value}: {r.metrics.bytes_lost / 1e6:.1f} MB")
    ax.set_xlabel("time (h)")
    ax.set_ylabel("bytes lost to overflow (MB)")
    ax.set_title("Data lost over the campaign")
    ax.legend(fontsize="small")
    return ax


def plot_sortie_routes(ax: Axes, result: CampaignResult, index: int) -> Axes:
    """The routes of sortie ``index`` over the network as it stood at its launch."""
    sortie = result.sorties[index]
    plot_routes(ax, sortie.scenario, sortie.plan)
    ax.set_title(f"{result.method.value}: sortie {index} at {sortie.launch_s / 3600:.2f} h", fontsize="small")
    return ax
