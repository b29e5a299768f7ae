"""The anytime1s suite: memetic at a short limit against PyVRP at a longer one, and the stages."""

import argparse
import os

import numpy as np
import pytest

from uav_fleet_planner.bench.anytime import DIRECTION, StagedMemetic, pair_table, stage_table
from uav_fleet_planner.bench.runner import THREAD_VARIABLES, Row
from uav_fleet_planner.cli import bench as cli
from uav_fleet_planner.core.problem import Problem
from uav_fleet_planner.core.search import warm_up


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    return parser.parse_args(argv)


def run(group: str, solver: str, seed: int, score: float, budget: float) -> Row:
    return Row(f"{group}-s{seed}", "anytime", group, solver, seed, score, 1, None, None, budget, True, budget=budget)


def test_pair_table_gives_medians_their_ratio_and_the_worst_seed():
    rows = [run("s", "memetic", seed, score, 1.0) for seed, score in [(0, 10.0), (1, 12.0), (2, 9.0)]]
    rows += [run("s", "pyvrp", seed, score, 10.0) for seed, score in [(0, 10.0), (1, 10.0), (2, 10.0)]]
    header, cells = pair_table(rows, [(1.0, 10.0)])
    assert header == ["shape", "memetic 1 s", "pyvrp 10 s", "ratio 1/10", "worst seed"]
    assert cells == [["s", "10.00", "10.00", "1.000", "0.900"]]
    assert ">= 1: memetic collects at least as much" in DIRECTION


def test_staged_memetic_keeps_the_stages_of_each_run():
    rng = np.random.default_rng(0)
    problem = Problem(xy=rng.uniform(0, 100, (30, 2)), prize=rng.integers(1, 5, 30), service=np.zeros(30),
                      start_xy=[[0, 0]] * 2, end_xy=[0, 0], speed=1.0, budget=150.0, name="line")
    warm_up()  # loading the compiled kernels is not charged to the 0.2 s
    memetic = StagedMemetic()
    routes = memetic(problem, 0.2, 0)
    assert routes and set(memetic.runs) == {("line", 0, 0.2)}
    header, cells = stage_table(memetic, {"line": "l"}, 0.2)
    assert header[0] == "shape" and header[-1] == "generations" and "first local search" in header
    assert cells[0][0] == "l" and float(cells[0][-1]) >= 1


def test_cli_anytime1s_prints_both_pairs_the_load_and_the_stages(capsys, monkeypatch):
    pytest.importorskip("pyvrp")
    for var in THREAD_VARIABLES:
        monkeypatch.setenv(var, os.environ.get(var, ""))
    args = parse(["bench", "--suite", "anytime1s", "--shapes", "far_starts", "--seeds", "0",
                  "--pairs", "0.3:0.3,0.2:0.2"])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "load average at start" in text and "load average at end" in text
    assert "ratio 0.3/0.3" in text and "ratio 0.2/0.2" in text and DIRECTION in text
    assert "Memetic search at 0.3 s, mean seconds per stage" in text and "far_starts" in text


def test_cli_anytime1s_bad_pairs_is_a_one_line_error(capsys):
    with pytest.raises(SystemExit):
        parse(["bench", "--suite", "anytime1s", "--pairs", "1:0"])
    assert "every MEMETIC:PYVRP time must be > 0" in capsys.readouterr().err
