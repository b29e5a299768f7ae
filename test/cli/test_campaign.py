"""``uav-fleet campaign`` on the two-sensor instance: table, fleet search, figures, bad options."""

import copy

import pytest
import yaml

from uav_fleet_planner.cli import main

from ..core.campaign.conftest import TWO_SENSORS

FAST = ["--horizon-h", "0.5", "--generations", "2", "--population", "4", "--max-uavs", "2"]


def scenario_file(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(copy.deepcopy(TWO_SENSORS)))
    return path


def test_campaign_prints_the_table_and_writes_the_figures(tmp_path, capsys):
    """Exit 0; one table row per method, the fleet search's answer, and every figure on disk."""
    pytest.importorskip("pyvrp")
    out = tmp_path / "out"
    assert main(["campaign", str(scenario_file(tmp_path)), *FAST, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for method in ("lookahead", "myopic", "overdue", "pyvrp"):
        assert any(line.strip().startswith(method) for line in text.splitlines())
        assert (out / f"buffer_levels_{method}.png").stat().st_size > 0
        assert (out / f"sorties_{method}.png").stat().st_size > 0
    assert "smallest fleet that loses nothing" in text
    assert "total loss MB" in text and "age viol." in text
    assert "no plan loses less than" in text and "look-ahead / pyvrp: total loss after the first sortie" in text
    assert (out / "bytes_lost.png").stat().st_size > 0
    assert (out / "table.txt").read_text().strip() in text


def test_bad_options_exit_2_with_one_line(tmp_path, capsys):
    """A bad setting or method: exit code 2 and one error line naming it."""
    path = str(scenario_file(tmp_path))
    assert main(["campaign", path, "--recharge-s", "-5", "--no-fleet-search"]) == 2
    err = capsys.readouterr().err.strip()
    assert "recharge_s" in err and len(err.splitlines()) == 1
    assert main(["campaign", path, "--uavs", "0"]) == 2
    assert "--uavs" in capsys.readouterr().err
    assert main(["campaign", path, "--methods", "lookahead,greedy"]) == 2
    assert "--methods" in capsys.readouterr().err
    assert main(["campaign", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml" in capsys.readouterr().err


def test_sensors_not_kept_fresh_are_named_with_the_reason(tmp_path, capsys):
    """max_age of half a read cycle for sensor 1 (read cycle 3600 s), far shorter than the sortie
    cycle: every method says it could not keep sensor 1 fresh, and why."""
    d = copy.deepcopy(TWO_SENSORS)
    d["sensors"][0]["max_age_s"] = 120
    path = tmp_path / "stale.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["campaign", str(path), *FAST, "--methods", "lookahead,overdue", "--no-fleet-search",
                 "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    for method in ("lookahead", "overdue"):
        assert (f"{method}: not kept fresh: sensors 1: max_age_s 120 s is shorter than the campaign's "
                "sortie cycle") in text
