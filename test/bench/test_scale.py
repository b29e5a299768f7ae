"""The scale suite: a large scenario from a seed, benched through the CLI."""

from uav_fleet_planner.cli import main
from uav_fleet_planner.bench.scale import large_scenario


def test_large_scenario_is_valid_sized_and_seeded() -> None:
    a, b = large_scenario(500, 7, seed=3), large_scenario(500, 7, seed=3)
    assert len(a.sensors) == 500 and len(a.uavs) == 7 and a == b
    assert large_scenario(500, 7, seed=4).sensors != a.sensors
    assert all(a.x_min <= s.x <= a.x_max and a.y_min <= s.y <= a.y_max for s in a.sensors)
    assert all(1.0 <= s.rho <= 100.0 for s in a.sensors)


def test_bench_scale_suite_times_the_pipeline_and_runs_the_peers(capsys) -> None:
    """Each size gets a whole-pipeline row (wall time, peak memory, checked plan), and a peer row."""
    code = main(["bench", "--suite", "scale", "--scale-sizes", "120x3", "--seeds", "1",
                 "--time-limit", "0.5", "--solvers", "memetic,paper"])
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("scale_120x3 "))
    cells = line.split()
    assert cells[1:4] == ["120", "3", "0.5"] and cells[11] == "yes"  # feasible
    wall, allowed, over = float(cells[4]), float(cells[5]), float(cells[6])
    assert allowed == 0.7 and abs(wall - allowed - over) <= 0.011
    assert code == (0 if cells[7] == "yes" else 1) and (cells[7] == "yes") == (over <= 0.005)
    assert any(x.startswith("scale_120x3-s1") and "paper" in x and x.endswith("yes") for x in out.splitlines())
    assert "of 1 runs within limit + max(5 %, 0.2 s)" in out


def test_bench_limits_suite_reports_every_run_against_its_allowance(capsys) -> None:
    """The limits suite runs the whole pipeline on every shape and size at every limit."""
    code = main(["bench", "--suite", "limits", "--scale-sizes", "300x4", "--seeds", "0", "--limits", "0.3",
                 "--solvers", "memetic"])
    out = capsys.readouterr().out
    rows = [x.split() for x in out.splitlines() if x.split()[3:4] == ["0.3"]]
    assert len(rows) == 7  # 5 shapes, the default scenario, 1 scale size
    within = sum(r[7] == "yes" for r in rows)
    assert f"{within} of 7 runs within limit" in out and "0 infeasible" in out
    assert code == (0 if within == 7 else 1)


def test_verdict_fails_the_bench_on_a_late_or_infeasible_run() -> None:
    """The pipeline suites exit 1 when a run passed limit + max(5 %, 0.2 s) or was infeasible."""
    from uav_fleet_planner.bench.pipeline import PipelineRow, verdict

    def row(wall: float, feasible: bool = True) -> PipelineRow:
        return PipelineRow("s", 10, 2, 1.0, wall, 100.0, 5.0, 3, feasible, "")

    assert verdict([row(1.1), row(1.2)]) == (
        "2 of 2 runs within limit + max(5 %, 0.2 s); closest to or past its allowance: +0.00 s (s, limit 1 s); "
        "0 infeasible", 0)
    text, code = verdict([row(1.1), row(1.25)])
    assert code == 1 and text.startswith("1 of 2 runs within") and "+0.05 s" in text
    assert verdict([row(1.0, feasible=False)])[1] == 1


def test_pipeline_with_no_time_left_says_the_plan_is_empty() -> None:
    """A limit far too short for even the collection points gives the empty plan, and says so."""
    from uav_fleet_planner.bench.pipeline import run_pipeline
    from uav_fleet_planner.core.pipeline import EMPTY_PLAN_NOTE

    row = run_pipeline(large_scenario(3000, 10, seed=0), 1e-4, seed=0)
    assert row.feasible and row.visited == 0 and row.note.startswith(EMPTY_PLAN_NOTE)


def test_replan_after_a_failure_is_checked_against_the_new_state() -> None:
    """The re-plan row is for the fleet half-way through its plan with the first UAV failed."""
    from uav_fleet_planner.bench.pipeline import mid_mission, run_replan
    from uav_fleet_planner.core import PlannerSettings, SearchSettings, plan_mission

    sc = large_scenario(150, 4, seed=2)
    state = mid_mission(plan_mission(sc, PlannerSettings(SearchSettings(generations=2))))
    assert [u.alive for u in state.uavs] == [False, True, True, True]
    row = run_replan(sc, 0.3, seed=2)
    assert row.scenario == "replan scale_150x4" and row.feasible and row.visited > 0
