"""Ctrl-C (SIGINT) and SIGTERM end every node executable with exit code 0 and no traceback,
while it runs, while it is still starting (the planner's first plan) and from its exec on (the
shebang blocks both signals until the entry point has its handler); nothing it runs keeps them blocked.
``scripts/sigint_loop.py`` repeats this over many whole-fleet runs."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = str(Path(__file__).parent / "fixtures" / "mission_scenario.yaml")
SIGNAL_BITS = 1 << (signal.SIGINT - 1) | 1 << (signal.SIGTERM - 1)
#: Every executable whose entry point catches the signals, with arguments that start it fully.
EXECUTABLES = {exe: ["--ros-args", "-p", f"scenario_file:={SCENARIO}", "-p", "uav_id:=uav_1"]
               for exe in ("planner", "uav_proxy", "coordinator", "sim_clock", "recorder", "web_view")}
EXECUTABLES["web_view"] += ["-p", "port:=0"]  # any free port: tests run in parallel
EXECUTABLES["fleet"] = ["--scenario", SCENARIO, "--dry-run"]  # never starts a fleet, even if the test fails


def _start(executable: str, *ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([str(LIB / executable), "--ros-args", "-p", f"scenario_file:={SCENARIO}", *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _ignore_sigint() -> None:
    """What a non-interactive bash does for a background job (``planner &`` in a script)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _status(pid: int) -> tuple[int, int]:
    """(blocked, caught) signal masks of the main thread of process ``pid``; (0, 0) once it has gone."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return 0, 0
    fields = dict(line.split(":", 1) for line in lines if line.startswith(("SigBlk", "SigCgt")))
    return int(fields["SigBlk"], 16), int(fields["SigCgt"], 16)


def _blocked(pid: int) -> int:
    """The SIGINT/SIGTERM bits that the main thread of process ``pid`` blocks.

    Threads and child processes start with the mask of the thread that makes them; library worker
    threads (BLAS, numba) block every signal on purpose, so only the main thread is looked at."""
    return _status(pid)[0] & SIGNAL_BITS


def _blocked_until_clear(pid: int, timeout: float = 10.0) -> int:
    """:func:`_blocked` read again until it is clear (0) or ``timeout`` passes; its last value.

    A library may hold a temporary mask for the length of one call (a wait with a signal mask, a
    vfork); a node that never unblocked the signals keeps them blocked throughout."""
    deadline = time.monotonic() + timeout
    while (blocked := _blocked(pid)) and time.monotonic() < deadline:
        time.sleep(0.05)  # polls for the event, bounded by the deadline
    return blocked


def _catches_sigterm(pid: int) -> bool:
    """True once the entry point has its handler (Python itself leaves SIGTERM alone)."""
    return bool(_status(pid)[1] & 1 << (signal.SIGTERM - 1))


def _interrupt_before_the_interpreter(executable: str, sigint_ignored: bool) -> subprocess.Popen:
    """Start ``executable`` and send it SIGINT while its main thread blocks exactly SIGINT and SIGTERM
    and its entry point has no handler yet: between the shebang's ``env`` and the entry point (a
    library may block every signal for a moment later on, hence "exactly")."""
    for _ in range(5):  # that lasts the interpreter's start-up (~0.1 s); a poll starved by load may miss it
        proc = subprocess.Popen([str(LIB / executable), *EXECUTABLES[executable]], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True,
                                preexec_fn=_ignore_sigint if sigint_ignored else None)
        while proc.poll() is None and not _catches_sigterm(proc.pid):
            if _status(proc.pid)[0] == SIGNAL_BITS:
                proc.send_signal(signal.SIGINT)
                return proc
        proc.kill()
        proc.communicate()
    pytest.fail(f"{executable} never ran with SIGINT and SIGTERM blocked before its entry point's handler")


def _session(pid: int) -> int:
    """The session id of process ``pid`` (-1 once it has gone)."""
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[3])
    except (OSError, IndexError, ValueError):
        return -1


def _output_after_the_signal(proc: subprocess.Popen, what: str, timeout: float) -> str:
    """The rest of the output of a process just signalled, once it has exited (killed after ``timeout`` s)."""
    try:
        return proc.communicate(timeout=timeout)[0]
    except subprocess.TimeoutExpired:
        pytest.fail(f"{what} still runs {timeout:g} s after the first signal")
    finally:
        proc.kill()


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


# timing-sensitive (reads the running node's signal mask): run after the parallel suite, alone
@pytest.mark.serial
@pytest.mark.parametrize("executable, ready, sig", [
    ("planner", "plan 0", signal.SIGINT),
    ("coordinator", "state in", signal.SIGINT),
    ("sim_clock", "state in", signal.SIGTERM),
    ("uav_proxy", "status at", signal.SIGINT),
])
def test_a_running_node_exits_0_on_a_signal(executable, ready, sig) -> None:
    extra = {"uav_proxy": ["-p", "uav_id:=uav_1"], "planner": ["-p", "generations:=5"]}  # a quick plan 0
    proc = _start(executable, *extra.get(executable, []))
    try:
        _wait_for(proc, ready)
        blocked = _blocked_until_clear(proc.pid)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0 and "Traceback" not in out, out[-2000:]
    assert blocked == 0, f"the running {executable} blocks SIGINT/SIGTERM (mask bits {blocked:#x})"


@pytest.mark.parametrize("start", ["terminal", "SIGINT ignored"])
@pytest.mark.parametrize("executable", sorted(EXECUTABLES))
def test_a_sigint_from_the_first_millisecond_ends_the_executable_with_exit_0(executable, start) -> None:
    """SIGINT sent as soon as the shebang's ``env`` has blocked it, i.e. before the interpreter even
    started (~1 ms after exec), stays pending and ends the process with exit 0 once the entry point
    unblocks it: also where SIGINT is ignored at exec, which would otherwise discard it."""
    proc = _interrupt_before_the_interpreter(executable, start == "SIGINT ignored")
    out = _output_after_the_signal(proc, f"{executable} ({start})", 60)
    assert proc.returncode == 0 and "Traceback" not in out, f"exit {proc.returncode}: {out[-2000:]}"


def test_the_fleet_and_every_node_it_starts_run_with_the_signals_unblocked() -> None:
    """The fleet runner unblocks SIGINT/SIGTERM before it starts a child, and each node unblocks
    them in its own process, so none keeps them blocked; Ctrl-C then stops all."""
    fleet = subprocess.Popen([str(LIB / "fleet"), "--scenario", SCENARIO, "--count", "1", "--no-web",
                              "--time-scale", "20"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while True:
            children = [int(p) for p in Path(f"/proc/{fleet.pid}/task/{fleet.pid}/children").read_text().split()]
            masks = {pid: _blocked(pid) for pid in [fleet.pid, *children]}
            if len(children) == 4 and all(map(_catches_sigterm, children)) and not any(masks.values()):
                break  # sim_clock, planner, uav_1's proxy, coordinator, each past its entry point's unblock
            assert fleet.poll() is None and time.monotonic() < deadline, f"{children=}, blocked: {masks}"
            time.sleep(0.1)
        fleet.send_signal(signal.SIGINT)
        assert fleet.wait(timeout=60) == 0
    finally:
        fleet.kill()
        for pid in children:  # the fleet kills its nodes after STOP_WAIT_S; here only when it was killed itself
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_a_sigint_while_the_fleet_starts_its_nodes_stops_those_already_started() -> None:
    """SIGINT as soon as ``fleet`` has started its first node, while it starts the others: it exits 0
    and leaves no node running (each node was stopped with SIGINT, or never started)."""
    fleet = subprocess.Popen([str(LIB / "fleet"), "--scenario", SCENARIO, "--count", "1", "--no-web"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not Path(f"/proc/{fleet.pid}/task/{fleet.pid}/children").read_text().split():
            assert fleet.poll() is None and time.monotonic() < deadline, "the fleet started no node"
        fleet.send_signal(signal.SIGINT)
        code = fleet.wait(timeout=60)
        left = [d.name for d in Path("/proc").iterdir() if d.name.isdigit() and _session(int(d.name)) == fleet.pid]
        assert code == 0 and not left, f"exit {code}, processes of the fleet left running: {left}"
    finally:
        try:
            os.killpg(fleet.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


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
    generations of the default scenario, seconds of numba kernels) and once it spins idle (after a
    first plan of 5 generations)."""
    quick = ["-p", "generations:=5"] if when == "idle" else []
    proc = subprocess.Popen([str(LIB / "planner"), "--ros-args", "-p", "new_mission:=true", *quick],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=_ignore_sigint)
    try:
        lines = _wait_for(proc, ready)
        proc.send_signal(signal.SIGINT)
        out = _output_after_the_signal(proc, f"the planner ({when})", 20)
    finally:
        proc.kill()
    out = "".join(lines) + out
    assert proc.returncode == 0 and "Traceback" not in out, out[-2000:]
    assert ("plan 0" in out) == (when == "idle"), out[-2000:]


STUCK_NODE = """
import ctypes, sys, threading
from rclpy.node import Node
from uav_fleet_planner.nodes.lifecycle import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")
        self.timer = self.create_timer(0.05, self.on_timer)  # "ready" once spinning: the node is built

    def on_timer(self):
        self.timer.cancel()
        print("ready", flush=True)
        if "callback" in sys.argv:
            threading.Event().wait()  # a callback that never returns: the spin loop never sees the stop

    def destroy_node(self):
        if "clean-up" in sys.argv:
            threading.Event().wait()  # a teardown that never returns
        if "locked clean-up" in sys.argv:
            ctypes.PyDLL(None).sleep(600)  # a C call that blocks holding the interpreter lock

sys.exit(run_node(Stuck, "stuck", args=sys.argv))
"""


@pytest.mark.parametrize("stuck, timeout, line", [
    ("clean-up", "CLEANUP_TIMEOUT_S", "clean-up took over {} s"),
    ("callback", "STOP_TIMEOUT_S", "still running {} s after the stop signal"),
])
def test_a_node_stuck_after_ctrl_c_still_ends_with_exit_0(stuck, timeout, line) -> None:
    """A SIGINT to a node whose clean-up never returns (ends after CLEANUP_TIMEOUT_S), or whose
    callback never returns so that its loop never sees the stop (ends STOP_TIMEOUT_S after the
    signal): exit 0 anyway, with one line saying so."""
    from uav_fleet_planner.nodes import lifecycle

    limit = getattr(lifecycle, timeout)
    proc = subprocess.Popen([sys.executable, "-c", STUCK_NODE, stuck], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(proc, "ready")
        proc.send_signal(signal.SIGINT)
        out = _output_after_the_signal(proc, f"a node with a stuck {stuck}", limit + 30)
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    assert line.format(f"{limit:g}") in out and "Traceback" not in out, out


def test_a_node_whose_clean_up_blocks_holding_the_interpreter_lock_ends_with_every_threads_stack() -> None:
    """A clean-up stuck in a C call that holds the interpreter lock (no Python thread can run, so
    neither watchdog): faulthandler's thread ends the process after LOCKED_CLEANUP_TIMEOUT_S,
    printing where each thread is, with exit code 1."""
    from uav_fleet_planner.nodes.lifecycle import LOCKED_CLEANUP_TIMEOUT_S

    proc = subprocess.Popen([sys.executable, "-c", STUCK_NODE, "locked clean-up"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(proc, "ready")
        proc.send_signal(signal.SIGINT)
        out = _output_after_the_signal(proc, "a node with a clean-up holding the interpreter lock",
                                       LOCKED_CLEANUP_TIMEOUT_S + 30)
    finally:
        proc.kill()
    assert proc.returncode == 1, out
    assert re.search(r"Timeout \(\d+:\d\d:\d\d\)!", out) and "in destroy_node" in out and "clean-up took over" not in out, out
