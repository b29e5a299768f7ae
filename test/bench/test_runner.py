"""The bench loop: infeasible or crashing solvers are reported, gaps and summaries, the CLI."""

import argparse
import json
import os

import numpy as np
import pytest

from uav_fleet_planner.cli import bench as cli
from uav_fleet_planner.bench.runner import (
    Instance,
    THREAD_VARIABLES,
    Row,
    available_solvers,
    gap,
    run_bench,
    summarize,
    write_csv,
)
from uav_fleet_planner.bench.top import DEFAULT_TOP_DIR
from uav_fleet_planner.core.problem import Problem


def line_problem() -> Problem:
    """Nodes at x = 1, 2, 3 on a line; one vehicle from 0 and back with budget 4.5."""
    return Problem(xy=[[1, 0], [2, 0], [3, 0]], prize=[1, 2, 4], service=[0, 0, 0],
                   start_xy=[[0, 0]], end_xy=[0, 0], speed=1.0, budget=4.5, name="line")


def good(problem, time_limit, seed):
    return [[0, 1]]  # 4.0 long, prize 3


def over_budget(problem, time_limit, seed):
    return [[0, 1, 2]]  # 6.0 long


def twice(problem, time_limit, seed):
    return [[1, 1]]


def crashing(problem, time_limit, seed):
    raise RuntimeError("boom")


def test_gap():
    assert gap(90, 100) == pytest.approx(0.1)
    assert gap(0, 0) == 0.0 and gap(100, 100) == 0.0
    assert gap(110, 100) == pytest.approx(-0.1)  # better than best known stays visible
    assert gap(5, None) is None


def test_infeasible_and_crashing_solvers_score_zero_with_the_reason():
    inst = Instance("line", "top", "p9", line_problem(), best_known=6.0)
    solvers = {"good": good, "over": over_budget, "twice": twice, "crash": crashing}
    rows = {r.solver: r for r in run_bench([inst], solvers, seeds=[0], time_limit=1.0)}
    assert rows["good"].feasible and rows["good"].score == 3 and rows["good"].visited == 2
    assert rows["good"].gap == pytest.approx(0.5)
    for name, words in [("over", "exceeds budget"), ("twice", "already visited"), ("crash", "boom")]:
        r = rows[name]
        assert not r.feasible and r.score == 0 and r.visited == 0 and words in r.reason
        assert r.gap == 1.0


def test_default_instances_run_their_own_seed_and_count_sensors():
    inst = Instance("default-s3", "default", "default", line_problem(),
                    sensors=np.array([2, 5, 1]), seeds=(3,))
    rows = run_bench([inst], {"good": good}, seeds=[0, 1, 2], time_limit=1.0)
    assert [(r.seed, r.sensors, r.gap) for r in rows] == [(3, 7, None)]


def row(instance, suite, group, solver, seed, score, gap_=None, feasible=True):
    return Row(instance, suite, group, solver, seed, score, 1, None, gap_, 1.0, feasible)


def test_summary_median_gap_per_set_and_ratios():
    rows = [
        row("d0", "default", "default", "memetic", 0, 10), row("d0", "default", "default", "pyvrp", 0, 8),
        row("d1", "default", "default", "memetic", 1, 30), row("d1", "default", "default", "pyvrp", 1, 12),
        row("d2", "default", "default", "memetic", 2, 20), row("d2", "default", "default", "pyvrp", 2, 0, feasible=False),
        row("p4.a", "top", "p4", "memetic", 0, 90, 0.1), row("p4.a", "top", "p4", "pyvrp", 0, 100, 0.0),
        row("p5.a", "top", "p5", "memetic", 0, 50, 0.5), row("p5.b", "top", "p5", "memetic", 0, 100, 0.0),
    ]
    s = {x.solver: x for x in summarize(rows)}
    assert s["memetic"].default_median == 20 and s["pyvrp"].default_median == 8
    assert s["memetic"].top_gap == {"p4": pytest.approx(0.1), "p5": pytest.approx(0.25)}
    assert s["memetic"].ratios == {"default/pyvrp": pytest.approx(60 / 20), "top/pyvrp": pytest.approx(0.9)}
    assert s["pyvrp"].infeasible == 1 and s["pyvrp"].ratios == {} and s["pyvrp"].runs == 4


def test_unknown_and_missing_solvers(monkeypatch):
    with pytest.raises(ValueError, match="unknown solver 'cplex'"):
        available_solvers(["cplex"])
    monkeypatch.setattr("importlib.util.find_spec", lambda name: None)
    solvers, messages = available_solvers(["pyvrp", "memetic"])
    assert solvers == {}
    assert "pip install .[bench]" in messages[0] and "memetic" in messages[1]


def parse(argv):
    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    return parser.parse_args(argv)


def test_cli_bench_top_with_peers(tmp_path, capsys, monkeypatch):
    for var in THREAD_VARIABLES:  # the bench pins them to 1; restore them afterwards
        monkeypatch.setenv(var, os.environ.get(var, ""))
    out = tmp_path / "out.csv"
    md = tmp_path / "out.md"
    args = parse(["bench", "--suite", "top", "--instances", "p4.2.a", "--solvers", "ortools,pyvrp",
                  "--time-limit", "0.5", "--seeds", "0", "--csv", str(out), "--markdown", str(md)])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "p4.2.a" in text and "gap p4" in text and "x top/pyvrp" in text
    lines = out.read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("instance,suite,group,solver,seed,score")
    assert all(",True," in line for line in lines[1:])
    assert "## Summary" in md.read_text()
    assert all(os.environ[var] == "1" for var in THREAD_VARIABLES)


def test_cli_missing_top_dir(tmp_path, capsys):
    args = parse(["bench", "--suite", "top", "--top-dir", str(tmp_path / "none"), "--solvers", "pyvrp"])
    assert args.func(args) == 2
    assert "--top-dir" in capsys.readouterr().err


def test_write_csv_round_trips_reasons(tmp_path):
    path = tmp_path / "rows.csv"
    write_csv([row("a", "top", "p4", "x", 0, 0, 1.0, feasible=False)], str(path))
    assert path.read_text().splitlines()[1].startswith("a,top,p4,x,0,0,1,,1.0,1.0,False,")


def test_default_top_dir_is_shipped_in_the_package():
    """The Chao instances come with the package: all 387 files, best-known scores and their source."""
    assert DEFAULT_TOP_DIR.resolve().parts[-3:] == ("bench", "data", "top")
    assert len(list((DEFAULT_TOP_DIR / "instances").glob("p*.txt"))) == 387
    assert len((DEFAULT_TOP_DIR / "best_known.csv").read_text().splitlines()) == 388
    assert "Chao" in (DEFAULT_TOP_DIR / "README.md").read_text()


def test_results_file_resumes_without_rerunning(tmp_path):
    """Rows appended to a results file are reused: a second bench runs only what is missing."""
    from uav_fleet_planner.bench.runner import append_result, read_results

    path = str(tmp_path / "results.jsonl")
    inst = Instance("line", "top", "p9", line_problem(), best_known=6.0)
    calls = []

    def counting(problem, time_limit, seed):
        calls.append(seed)
        return good(problem, time_limit, seed)

    first = run_bench([inst], {"good": counting}, seeds=[0], time_limit=1.0,
                      on_row=lambda r: append_result(path, r))
    again = run_bench([inst], {"good": counting}, seeds=[0, 1], time_limit=1.0, done=read_results(path))
    assert calls == [0, 1]
    assert again[0] == first[0] and again[1].seed == 1 and again[1].budget == 1.0


def test_hard_and_anytime_tables():
    """Instances above 0.5 % are listed with every solver beside; the curve gives medians and ratios."""
    from uav_fleet_planner.bench.runner import anytime_table, hard_table, top_set_table

    rows = [row("a", "top", "p9", "memetic", 0, 99.0, 0.01), row("a", "top", "p9", "pyvrp", 0, 100.0, 0.0),
            row("b", "top", "p9", "memetic", 0, 100.0, 0.0)]
    assert hard_table(rows) == (["instance", "memetic", "pyvrp"], [["a", "1.00%", "0.00%"]])
    sets = top_set_table(rows)[1]
    assert sets[0] == ["p9", "memetic", "2", "0.50%", "1.00%", "1", "0"]
    curve = [Row("s-0", "anytime", "s", solver, seed, score, 1, None, None, b, True, budget=b)
             for solver, score in [("memetic", 10.0), ("pyvrp", 8.0)] for seed in (0, 1) for b in (1.0, 3.0)]
    header, cells = anytime_table(curve)
    assert header == ["shape", "budget s", "median memetic", "median pyvrp", "x pyvrp"]
    assert cells == [["s", "1", "10", "8", "1.250"], ["s", "3", "10", "8", "1.250"]]


def test_cli_anytime_shapes_filter_runs_only_the_named_shapes(tmp_path, capsys, monkeypatch):
    for var in THREAD_VARIABLES:
        monkeypatch.setenv(var, os.environ.get(var, ""))
    results = tmp_path / "anytime.jsonl"
    args = parse(["bench", "--suite", "anytime", "--shapes", "far_starts", "--solvers", "memetic",
                  "--budgets", "0.3", "--seeds", "0", "--results", str(results)])
    assert args.func(args) == 0
    rows = [json.loads(line) for line in results.read_text().splitlines()]
    assert [(r["group"], r["solver"], r["feasible"]) for r in rows] == [("far_starts", "memetic", True)]
    assert "far_starts" in capsys.readouterr().out


def test_cli_anytime_unknown_shape_is_a_one_line_error(capsys):
    args = parse(["bench", "--suite", "anytime", "--shapes", "clustred", "--solvers", "memetic"])
    assert args.func(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["uav-fleet bench: error: --shapes: unknown shape 'clustred'; choose from uniform, clustered, "
                   "far_starts, mixed_fleet, far_dock, default"]
