"""The figures draw what they are given (Agg backend, no display)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from uav_fleet_planner.core.search.settings import SearchSettings
from uav_fleet_planner.core.pipeline import PlannerSettings, plan_mission  # noqa: E402
from uav_fleet_planner.core.plotting import (  # noqa: E402
    group_labels, plot_convergence, plot_routes, plot_sensor_groups, save_figure,
)
from uav_fleet_planner.core.scenario import load_scenario  # noqa: E402

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture(scope="module")
def case():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    return sc, plan_mission(sc, PlannerSettings(SearchSettings(population=8, generations=12)))


def test_sensor_groups(case):
    sc, plan = case
    labels = group_labels(sc, plan)
    assert labels == [0, 0, 1, 1, labels[4], labels[5], -1]  # the pairs by their UAVs; the dead one in none
    fig, ax = plt.subplots()
    plot_sensor_groups(ax, sc, labels)
    assert sum(len(c.get_offsets()) for c in ax.collections) == 7 + 1  # every sensor, plus the dead mark
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "no group (1)" in texts and "dock" in texts
    with pytest.raises(ValueError):
        plot_sensor_groups(ax, sc, [0, 1])
    plt.close(fig)


def test_routes(case):
    sc, plan = case
    fig, ax = plt.subplots()
    plot_routes(ax, sc, plan)
    lines = [line for line in ax.get_lines() if line.get_linestyle() == "-"]
    assert len(lines) == 2
    for line, u in zip(lines, plan.uavs):
        assert len(line.get_xdata()) == len(u.stops) + 2  # start, stops, dock
        assert line.get_xdata()[0] == u.start_x and line.get_ydata()[-1] == u.dock_y
    plt.close(fig)


def test_convergence_and_save(case, tmp_path):
    sc, plan = case
    fig, ax = plt.subplots()
    plot_convergence(ax, plan.history, "total_cost")
    assert list(ax.get_lines()[0].get_ydata()) == [h["total_cost"] for h in plan.history]
    ax.clear()
    plot_convergence(ax, plan.history, "time_difference", "collaborative")
    assert len(ax.get_lines()) == 2  # one per UAV
    assert ax.get_title() == "Time difference T_diff per UAV (s) (collaborative)"
    with pytest.raises(ValueError):
        plot_convergence(ax, plan.history, "speed")
    plt.close(fig)
    save_figure(tmp_path / "f.png", lambda a: plot_routes(a, sc, plan), lambda a: plot_convergence(a, plan.history))
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_routes_of_a_replan_mark_the_sensors_collected_before(case):
    from dataclasses import replace

    sc, plan = case
    later = replace(plan, collected=[plan.visited_sensors[0]])
    fig, ax = plt.subplots()
    plot_routes(ax, sc, later)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "collected before (1)" in texts
    plt.close(fig)


def test_a_uav_has_one_colour_in_every_figure_whatever_the_plans_order_of_uavs(case):
    from dataclasses import replace

    from matplotlib.colors import to_hex

    from uav_fleet_planner.core.plotting import colours, series_colours

    sc, plan = case
    second = plan.uavs[1].uav_id
    replanned = replace(plan, uavs=[plan.uavs[1], replace(plan.uavs[0], alive=False)])  # a re-plan, reordered
    fig, ax = plt.subplots()
    plot_routes(ax, sc, replanned)
    by_label = {line.get_label(): to_hex(line.get_color()) for line in ax.get_lines()}
    route = next(c for label, c in by_label.items() if label.startswith(f"{second}:"))
    assert route == by_label[f"start {second}"] == colours(sc)[second] != colours(sc)[plan.uavs[0].uav_id]
    legend = {t.get_text(): to_hex(h.get_color()) for t, h in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)
              if t.get_text().startswith(second)}
    assert set(legend.values()) == {route}
    ax.clear()
    plot_convergence(ax, plan.history, "time_difference", uavs=series_colours(sc, plan))
    assert {line.get_label(): to_hex(line.get_color()) for line in ax.get_lines()}[second] == route
    ax.clear()
    plot_sensor_groups(ax, sc, group_labels(sc, plan))
    groups = {t.get_text().split(" (")[0]: to_hex(c.get_facecolor()[0])
              for t, c in zip(ax.get_legend().get_texts(), ax.collections)}
    assert groups["SN-group 2"] == route
    plt.close(fig)
