"""Ctrl-C (SIGINT) and SIGTERM end every node executable with exit code 0 and no traceback,
while it runs and while it is still starting (the planner's first plan).
``scripts/sigint_loop.py`` repeats this over many whole-fleet runs."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")


def _start(executable: str, *ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([str(LIB / executable), "--ros-args", "-p", f"scenario_file:={SCENARIO}", *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _ignore_sigint() -> None:
    """What a non-interactive bash does for a background job (``planner &`` in a script)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _wait_for(proc: subprocess.Popen, text: str, timeout: float = 60.0) -> list[str]:
    """Lines of the process's output up to the first holding ``text``."""
    lines, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    pytest.fail(f"no {text!r} from {proc.args[0]}: {''.join(lines)[-2000:]}")


@pytest.mark.parametrize("executable, ready, sig", [
    ("planner", "plan 0", signal.SIGINT),
    ("coordinator", "state in", signal.SIGINT),
    ("sim_clock", "state in", signal.SIGTERM),
    ("uav_proxy", "status at", signal.SIGINT),
])
def test_a_running_node_exits_0_on_a_signal(executable, ready, sig) -> None:
    proc = _start(executable, *(["-p", "uav_id:=uav_1"] if executable == "uav_proxy" else []))
    try:
        _wait_for(proc, ready)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0 and "Traceback" not in out, out[-2000:]


def test_the_planner_exits_0_when_stopped_during_its_first_plan() -> None:
    """The default scenario's first plan takes seconds: SIGTERM then interrupts it."""
    proc = subprocess.Popen([str(LIB / "planner"), "--ros-args", "-p", "time_limit_s:=60.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = _wait_for(proc, "scenario 'mount_dandenong_128'")
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    out = "".join(lines) + out
    assert proc.returncode == 0 and "Traceback" not in out and "plan 0" not in out, out[-2000:]


@pytest.mark.parametrize("when, ready", [("planning", "scenario 'mount_dandenong_128'"), ("idle", "plan 0")])
def test_a_planner_started_with_sigint_ignored_exits_0_on_the_first_sigint(when, ready) -> None:
    """A bash script's ``planner & ...; kill -INT $!`` starts the node with SIGINT ignored (SIG_IGN
    inherited through exec); one SIGINT still ends it with exit 0, during the first plan (200
    generations of the default scenario, seconds of numba kernels) and once it spins idle."""
    proc = subprocess.Popen([str(LIB / "planner"), "--ros-args", "-p", "new_mission:=true"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=_ignore_sigint)
    try:
        lines = _wait_for(proc, ready)
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the planner ({when}) did not exit within 20 s of the first SIGINT")
    finally:
        proc.kill()
    out = "".join(lines) + out
    assert proc.returncode == 0 and "Traceback" not in out, out[-2000:]
    assert ("plan 0" in out) == (when == "idle"), out[-2000:]
