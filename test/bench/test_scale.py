"""The scale suite: a large scenario from a seed, benched through the CLI."""

from uav_fleet_planner.cli import main
from uav_fleet_planner.bench.scale import large_scenario


def test_large_scenario_is_valid_sized_and_seeded() -> None:
    a, b = large_scenario(500, 7, seed=3), large_scenario(500, 7, seed=3)
    assert len(a.sensors) == 500 and len(a.uavs) == 7 and a == b
    assert large_scenario(500, 7, seed=4).sensors != a.sensors
    assert all(a.x_min <= s.x <= a.x_max and a.y_min <= s.y <= a.y_max for s in a.sensors)
    assert all(1.0 <= s.rho <= 100.0 for s in a.sensors)


def test_bench_scale_suite_runs_and_checks_every_result(capsys) -> None:
    code = main(["bench", "--suite", "scale", "--scale-sensors", "120", "--scale-uavs", "3", "--seeds", "1",
                 "--time-limit", "0.5", "--solvers", "memetic"])
    out = capsys.readouterr()
    assert code == 0
    assert "scale_120x3-s1" in out.out and "yes" in out.out and "collection points" in out.err
