"""``uav-fleet plan`` on bad input: one ``error:`` line naming the file, field or option, exit 2."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uav_fleet_planner.cli import main
from uav_fleet_planner.core.scenario import MAX_FILE_BYTES, load_scenario, save_scenario

FIXTURES = Path(__file__).parents[1] / "core" / "fixtures"
TINY = FIXTURES / "tiny.yaml"
QUICK = ["--generations", "2", "--population", "8"]


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert "Traceback" not in captured.err and "first feasible" not in captured.out
    return lines[0]


def _scenario_with(tmp_path: Path, edit) -> Path:
    text = TINY.read_text()
    path = tmp_path / "edited.yaml"
    path.write_bytes(edit(text))
    return path


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("tiny", "t\xefny", 1).encode("latin-1"), "edited.yaml: line 1: byte 0xef is not UTF-8 text"),
    (lambda t: bytes(random.Random(1).randrange(256) for _ in range(4096)), "edited.yaml: "),
])
def test_undecodable_files_are_named_in_one_short_line(tmp_path, capsys, edit, message) -> None:
    path = _scenario_with(tmp_path, edit)
    assert main(["plan", str(path), *QUICK]) == 2
    line = _one_error_line(capsys)
    assert line.startswith(f"error: {tmp_path}/{message}") and len(line) < 300


def test_coordinates_of_1e300_name_the_field(tmp_path, capsys) -> None:
    sc = load_scenario(TINY)
    path = tmp_path / "huge.yaml"
    save_scenario(sc, path)
    path.write_text(path.read_text().replace("x_max: 1000.0", "x_max: 1.0e+300", 1))
    assert main(["plan", str(path), *QUICK]) == 2
    assert "huge.yaml: bounds.x_max: more than 1e+07 m from the origin (got 1e+300)" in _one_error_line(capsys)


@pytest.mark.parametrize("options, message", [
    (["--seed", "-1"], "error: seed: must be an integer in [0, 2^63), got -1"),
    (["--out", "/nonexistent/folder/plan.json"], "error: --out: folder /nonexistent/folder does not exist"),
    (["--figure", "/nonexistent/routes.png"], "error: --figure: folder /nonexistent does not exist"),
])
def test_bad_options_are_refused_before_planning(capsys, options, message) -> None:
    assert main(["plan", str(TINY), *QUICK, *options]) == 2
    assert _one_error_line(capsys) == message


def test_a_600000_sensor_file_is_refused_by_its_size_with_the_limit(tmp_path, capsys) -> None:
    """50 MB of sensors: refused before YAML parsing, with the limit stated."""
    path = tmp_path / "huge_network.yaml"
    head = TINY.read_text().split("sensors:")[0]
    line = "- {{id: {}, x: 500.0, y: 500.0, data_priority: 50.0, read_cycle_s: 3600.0, buffer_fill: 0.5}}\n"
    with path.open("w") as f:
        f.write(head + "sensors:\n")
        f.writelines(line.format(i) for i in range(600_000))
    assert path.stat().st_size > MAX_FILE_BYTES
    assert main(["plan", str(path), *QUICK]) == 2
    assert "larger than the limit of a scenario file, 8 MiB" in _one_error_line(capsys)


def test_ctrl_c_while_planning_is_one_line_and_exit_130(tmp_path) -> None:
    """A SIGINT to ``uav-fleet plan`` mid-search ends it with one line on stderr, no traceback."""
    searching = tmp_path / "searching"
    # the real CLI; the search's progress callback also touches ``searching`` (after generation 1)
    code = ("import sys, pathlib; import uav_fleet_planner.cli.plan as p; from uav_fleet_planner.cli import main\n"
            "plan_mission = p.plan_mission\n"
            "def traced(scenario, settings, progress):\n"
            "    def seen(generation, cost):\n"
            "        progress(generation, cost)\n"
            f"        if generation >= 1: pathlib.Path({str(searching)!r}).touch()\n"
            "    return plan_mission(scenario, settings, progress=seen)\n"
            "p.plan_mission = traced\n"
            "sys.exit(main(sys.argv[1:]))")
    # SIGINT as in a terminal, whatever this test process inherited (a job started with `&` in a
    # script ignores it, and so would the child)
    proc = subprocess.Popen([sys.executable, "-c", code, "plan", str(TINY), "--generations", "100000",
                             "--time-limit", "600"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not searching.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)  # polls for the event, bounded by the deadline
    if not searching.exists():
        proc.kill()
        raise AssertionError(f"the search never reached generation 1: {proc.communicate()}")
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        status = Path(f"/proc/{proc.pid}/status").read_text()
        proc.kill()
        out, err = proc.communicate()
        signals = [line for line in status.splitlines() if line.startswith(("State", "Sig"))]
        raise AssertionError(f"still running 60 s after SIGINT: {signals}; stdout {out!r}, stderr {err!r}")
    assert proc.returncode == 130 and err.strip() == "uav-fleet plan: interrupted", err


def test_sigint_seen_records_a_ctrl_c_that_still_raises_and_restores_the_default_handler() -> None:
    from uav_fleet_planner.cli.plan import sigint_seen

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal
    try:
        with sigint_seen() as seen:
            with pytest.raises(KeyboardInterrupt):  # os.kill runs the handler before it returns
                os.kill(os.getpid(), signal.SIGINT)
            assert seen == [signal.SIGINT]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)
