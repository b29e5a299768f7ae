"""The Chao TOP loader on the real benchmark files and on malformed text."""

from pathlib import Path

import numpy as np
import pytest

from uav_fleet_planner.bench.top import (
    DEFAULT_TOP_DIR,
    TopFormatError,
    load_top,
    read_best_known,
    read_top,
)
from uav_fleet_planner.core.problem import check_routes

GOOD = "n 4\nm 2\ntmax 7.5\n0\t0\t0\n1\t0\t10\n2\t0\t5\n3\t0\t0\n"


def test_reads_p4_2_a():
    p = read_top(DEFAULT_TOP_DIR / "instances" / "p4.2.a.txt")
    assert (p.name, p.n, p.q) == ("p4.2.a", 98, 2)  # n 100 counts the start and the end
    assert np.all(p.budget == 25.0) and np.all(p.speed == 1.0)
    assert np.all(p.service == 0.0) and np.all(p.fixed_time == 0.0)
    assert np.allclose(p.start_xy, [18.19, 6.32]) and p.prize.sum() == 1306
    assert p.xy[0].tolist() == [15.52, 28.03] and p.prize[0] == 7


def test_travel_time_is_float_euclidean_distance(tmp_path: Path):
    path = tmp_path / "p9.2.a.txt"
    path.write_text("n 3\nm 1\ntmax 2.9\n0\t0\t0\n1\t1\t3\n2\t0\t0\n")
    p = read_top(path)
    assert p.route_duration(0, [0]) == pytest.approx(2 * np.sqrt(2))
    assert check_routes(p, [[0]]) == []
    path.write_text("n 3\nm 1\ntmax 2.8\n0\t0\t0\n1\t1\t3\n2\t0\t0\n")
    assert check_routes(read_top(path), [[0]]) != []


@pytest.mark.parametrize(
    "text, line, words",
    [
        ("m 2\nn 4\ntmax 7.5\n", 1, "expected 'n <value>'"),
        ("n 4\nm 2\ntmax seven\n", 3, "not a number"),
        ("n 4\nm 2\n", 3, "missing 'tmax"),
        (GOOD.replace("2\t0\t5", "2\t0"), 6, "expected 'x y score'"),
        (GOOD.replace("1\t0\t10", "1\tx\t10"), 5, "expected 'x y score'"),
        ("\n".join(GOOD.splitlines()[:-1]), 7, "expected 4 node lines"),
        (GOOD + "4\t0\t1\n", 8, "unexpected text"),
        (GOOD.replace("m 2", "m 0"), 2, "vehicle count"),
    ],
)
def test_malformed_file_names_file_and_line(tmp_path: Path, text: str, line: int, words: str):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(TopFormatError) as err:
        read_top(path)
    assert str(err.value).startswith(f"{path}:{line}: ") and words in str(err.value)


def test_best_known_and_sample_over_sets():
    bks = read_best_known(DEFAULT_TOP_DIR / "best_known.csv")
    assert len(bks) == 387 and bks["p4.2.a"] == 206 and bks["p1.2.a"] == 0
    picked = load_top(DEFAULT_TOP_DIR, sample=10, sets=[4, 5, 7])
    assert [t.set_id for t in picked] == [4] * 4 + [5] * 3 + [7] * 3
    assert len({t.name for t in picked}) == 10
    assert all(t.best_known == bks[t.name] for t in picked)
    assert [t.name for t in load_top(DEFAULT_TOP_DIR, sample=10, sets=[4, 5, 7])] == [
        t.name for t in picked
    ]


def test_named_instances_and_missing_paths(tmp_path: Path):
    assert [t.name for t in load_top(DEFAULT_TOP_DIR, names=["p5.3.k", "p4.2.a"])] == ["p5.3.k", "p4.2.a"]
    with pytest.raises(FileNotFoundError, match="p9.9.z"):
        load_top(DEFAULT_TOP_DIR, names=["p9.9.z"])
    with pytest.raises(FileNotFoundError, match="--top-dir"):
        load_top(tmp_path / "nowhere")
