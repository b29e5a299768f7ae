"""The paper's figures on a matplotlib ``ax``: SN-groups (Fig. 5), routes (Figs. 6-7), convergence (Figs. 8-9)."""

from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.ticker import MaxNLocator

from .colours import uav_colours
from .plan import Plan
from .scenario import Scenario

#: Per-generation series of a search history that :func:`plot_convergence` can draw.
SERIES = ("total_cost", "vehicle_cost", "violation", "time_difference")
_TITLES = {"total_cost": "Total mission cost", "vehicle_cost": "Operation cost per UAV",
           "violation": "Time violation per UAV (s)", "time_difference": "Time difference T_diff per UAV (s)"}


def group_labels(scenario: Scenario, plan: Plan) -> list[int]:
    """Per sensor of ``scenario`` the index (in ``scenario.uavs``) of the UAV whose SN-group holds it, -1: none."""
    index = {u.id: k for k, u in enumerate(scenario.uavs)}
    owner = {i: index[u] for u, ids in plan.groups.items() for i in ids}
    return [owner.get(s.id, -1) for s in scenario.sensors]


def colours(scenario: Scenario) -> dict[str, str]:
    """UAV id -> its colour in every figure (and on the operator page): by the scenario's UAV order."""
    return uav_colours([u.id for u in scenario.uavs])


def series_colours(scenario: Scenario, plan: Plan) -> dict[str, str]:
    """The plan's vehicles (its alive UAVs, in order: the columns of its search history) -> colour."""
    colour = colours(scenario)
    return {u.uav_id: colour[u.uav_id] for u in plan.uavs if u.alive}


def _draw_map(ax: Axes, scenario: Scenario) -> None:
    colour = colours(scenario)
    for u in scenario.uavs:
        ax.plot(u.start_x, u.start_y, "s", color=colour[u.id], ms=9, mec="k", label=f"start {u.id}")
    ax.plot(scenario.dock_x, scenario.dock_y, "*", color="gold", ms=16, mec="k", label="dock")
    ax.set_xlim(scenario.x_min, scenario.x_max)
    ax.set_ylim(scenario.y_min, scenario.y_max)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")


def plot_sensor_groups(ax: Axes, scenario: Scenario, labels: Sequence[int] | Mapping[int, int]) -> Axes:
    """Fig. 5: sensors coloured by SN-group; ``labels`` per sensor (in scenario order, or by id), -1 = none.
    Group ``g`` is the SN-group of the scenario's ``g``-th UAV and takes its colour."""
    if isinstance(labels, Mapping):
        labels = [labels.get(s.id, -1) for s in scenario.sensors]
    labels = np.asarray(labels, dtype=int)
    if len(labels) != len(scenario.sensors):
        raise ValueError(f"{len(labels)} labels for {len(scenario.sensors)} sensors")
    xy = np.array([(s.x, s.y) for s in scenario.sensors]).reshape(-1, 2)
    palette = list(colours(scenario).values())
    for g in sorted(set(labels.tolist())):
        m = labels == g
        colour, name = ("lightgrey", "no group") if g < 0 else (palette[g % len(palette)], f"SN-group {g + 1}")
        ax.scatter(xy[m, 0], xy[m, 1], s=22, color=colour, edgecolor="k", linewidth=0.3,
                   label=f"{name} ({int(m.sum())})")
    dead = np.array([not s.alive for s in scenario.sensors], dtype=bool)
    if dead.any():
        ax.scatter(xy[dead, 0], xy[dead, 1], marker="x", color="k", s=30, label="dead")
    _draw_map(ax, scenario)
    ax.set_title("Sensor network groups")
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax


def plot_routes(ax: Axes, scenario: Scenario, plan: Plan) -> Axes:
    """Figs. 6-7: each UAV's route start -> stops -> dock; sensors collected before the plan
    (a re-plan) as black crosses, sensors left out in grey."""
    visited = set(plan.visited_sensors)
    done = set(plan.collected)
    xy = {s.id: (s.x, s.y) for s in scenario.sensors}
    earlier = [xy[i] for i in xy if i in done]
    if earlier:
        ax.scatter(*np.array(earlier).T, s=14, marker="x", color="k", linewidth=0.6,
                   label=f"collected before ({len(earlier)})")
    other = [xy[i] for i in xy if i not in visited and i not in done]
    if other:
        ax.scatter(*np.array(other).T, s=14, color="lightgrey", edgecolor="grey", linewidth=0.3,
                   label=f"not visited ({len(other)})")
    colour = colours(scenario)
    for u in plan.uavs:
        if not u.alive:
            continue
        path = np.array([(u.start_x, u.start_y)] + [(s.x, s.y) for s in u.stops] + [(u.dock_x, u.dock_y)])
        ax.plot(path[:, 0], path[:, 1], "-", color=colour[u.uav_id], lw=1.2,
                label=f"{u.uav_id}: {len(u.sensor_ids)} sensors, {u.duration_s:.0f} s")
        pts = [xy[i] for i in u.sensor_ids if i in xy]
        if pts:
            ax.scatter(*np.array(pts).T, s=14, color=colour[u.uav_id], edgecolor="k", linewidth=0.3)
    _draw_map(ax, scenario)
    ax.set_title(f"Routes ({plan.mode}, {plan.algorithm})")
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax


def plot_convergence(ax: Axes, history: Sequence[Mapping | object], what: str = "total_cost", label: str = "",
                     uavs: Mapping[str, str] | None = None) -> Axes:
    """Figs. 8-9: one series of the search ``history`` (records or their dicts) over generations;
    ``label`` is added to the title. ``uavs``: UAV id -> colour of each column of a per-UAV series,
    in the plan's vehicle order (:func:`series_colours`); None: ``U_1``, ``U_2``, ... by position."""
    if what not in SERIES:
        raise ValueError(f"what: {what!r} is not one of {SERIES}")
    recs = [h if isinstance(h, Mapping) else vars(h) for h in history]
    gen = [r["generation"] for r in recs]
    values = np.array([r[what] for r in recs], dtype=float)
    style = "o-" if len(gen) <= 12 else "-"  # a short run shows its generations as points
    if values.ndim == 1:
        ax.plot(gen, values, style, color="C0", ms=4)
    else:
        columns = values.shape[1] if len(values) else 0
        named = dict(uavs) if uavs else uav_colours([f"U_{k + 1}" for k in range(columns)])
        for k, (name, colour) in enumerate(list(named.items())[:columns]):
            ax.plot(gen, values[:, k], style, color=colour, ms=4, label=name)
        ax.legend(fontsize="x-small")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_title(f"{_TITLES[what]} ({label})" if label else _TITLES[what])
    return ax


def save_figure(path, *draw: Callable[[Axes], object], columns: int | None = None) -> None:
    """Save one panel per ``draw(ax)`` callable to ``path``, row by row in ``columns`` columns
    (default: all in one row; no empty panels in the last row); drawn on a bare Figure, so no
    display is needed."""
    from matplotlib.figure import Figure

    columns = columns or len(draw)
    rows = -(-len(draw) // columns)
    fig = Figure(figsize=(6.5 * columns, 5.5 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, fn in zip(axes, draw):
        fn(ax)
    for ax in axes[len(draw):]:  # the last row's unused panels
        ax.remove()
    fig.savefig(path, dpi=110)
