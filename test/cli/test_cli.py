"""``uav-fleet plan`` and ``uav-fleet compare`` through ``uav_fleet_planner.cli.main``."""

import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from uav_fleet_planner.cli import main  # noqa: E402
from uav_fleet_planner.core.plan import check_plan, plan_from_json  # noqa: E402
from uav_fleet_planner.core.scenario import load_scenario  # noqa: E402

FIXTURES = Path(__file__).parents[1] / "core" / "fixtures"
TINY = str(FIXTURES / "tiny.yaml")
QUICK = ["--generations", "10", "--population", "8"]


def test_plan_writes_json_and_figure(tmp_path, capsys):
    out, fig = tmp_path / "plan.json", tmp_path / "routes.png"
    assert main(["plan", TINY, "--mode", "non_collaborative", "--seed", "3", *QUICK,
                 "--out", str(out), "--figure", str(fig)]) == 0
    text = capsys.readouterr().out
    assert "tiny: non_collaborative memetic, seed 3" in text and "6/6" in text
    plan = plan_from_json(out.read_text())
    assert (plan.mode, plan.seed) == ("non_collaborative", 3)
    assert check_plan(load_scenario(TINY), plan) == []
    assert fig.read_bytes()[:4] == b"\x89PNG"


def test_plan_default_scenario(capsys):
    assert main(["plan", "--generations", "2", "--population", "8"]) == 0  # ended by generations, under any load
    out = capsys.readouterr().out
    assert "mount_dandenong_128: collaborative memetic" in out
    assert "first feasible plan after" in out and "(2 generations)" in out


def test_plan_says_when_the_limit_was_too_short_for_any_plan(capsys):
    assert main(["plan", "--time-limit", "0.0001"]) == 0
    out = capsys.readouterr().out
    assert "note: time limit too short for a first feasible plan: the routes are empty (trivially feasible)" in out
    assert "0/128" in out


def test_plan_bad_scenario_exits_2(capsys):
    assert main(["plan", str(FIXTURES / "bad_nan.yaml")]) == 2
    assert "bad_nan.yaml: sensors[3].x: not a finite number (nan)" in capsys.readouterr().err


def test_compare_writes_tables(tmp_path, capsys):
    assert main(["compare", TINY, *QUICK, "--out-dir", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    header = next(line for line in text.splitlines() if line.startswith("Index"))
    assert header.split()[2:] == ["non_collaborative", "collaborative", "paper", "non_collaborative", "paper",
                                  "collaborative"]
    rows = list(csv.reader((tmp_path / "table1.csv").open()))
    assert rows[0] == ["index", "uav", "non_collaborative", "collaborative", "paper non_collaborative",
                       "paper collaborative"]
    visited = [r for r in rows if r[0] == "Visited sensors" and r[1] == "sum"][0]
    assert visited[2:] == ["6/6", "6/6", "99/128", "126/128"]
    assert "| Visited sensors | sum | 6/6 | 6/6 | 99/128 | 126/128 |" in (tmp_path / "table1.md").read_text()
    for mode in ("non_collaborative", "collaborative"):
        assert json.loads((tmp_path / f"plan_{mode}.json").read_text())["mode"] == mode
    for name in ("groups", "routes", "convergence"):
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
