"""The real ros2cli and ``ros2 launch`` for the ``ros`` tests: set up once, run in a shell's environment.

The tools come from ``../shared/ros2`` beside the clone (``setup.sh CHECKOUT`` installs them into
the checkout's ``.venv`` and prints the ``env.sh`` to source); without it every test here skips,
saying why. The setup runs once per test process under an fcntl lock (pytest-xdist workers
share the venv). Commands run from a temporary folder outside the clone, on this process's
``ROS_DOMAIN_ID`` (taken from the environment), like a user's shell after ``source env.sh``.
A launched fleet runs in its own process group and is stopped by its process id.
"""

from __future__ import annotations

import fcntl
import os
import pty
import re
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SHARED_ROS2 = ROOT.parent / "shared" / "ros2"
SCENARIO = str(ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml")
DOC = ROOT / "docs" / "launch.md"


def doc_commands(page: Path = DOC) -> list[str]:
    """Every command line of the fenced ``bash`` blocks of ``page`` (default docs/launch.md;
    ``\\``-continued lines joined)."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", page.read_text(), re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip()
            if line and not line.startswith("#"):
                commands.append(re.sub(r"\s+", " ", line))
    return commands


def documented(command: str, page: Path = DOC) -> str:
    """``command``, after checking that ``page`` (default docs/launch.md) shows it as written (so
    page and tests agree)."""
    assert command in doc_commands(page), f"{page.relative_to(ROOT)} has no bash line {command!r}"
    return command


class Ros2:
    """A shell with the real tools sourced: :meth:`run` a command line, :meth:`start` a long one."""

    root, scenario, doc = ROOT, SCENARIO, DOC
    documented = staticmethod(documented)

    def __init__(self, env: dict[str, str], cwd: Path) -> None:
        self.env, self.cwd = env, cwd

    def run(self, command: str, timeout: float = 60.0, check: bool = True) -> subprocess.CompletedProcess:
        """Run ``command`` (a shell line); with ``check`` a non-zero exit fails the test with its output."""
        done = subprocess.run(["bash", "-c", command], env=self.env, cwd=self.cwd, capture_output=True, text=True,
                              timeout=timeout)
        if check:
            assert done.returncode == 0, f"{command}: exit {done.returncode}\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
        return done

    def until(self, command: str, condition: Callable[[str], bool], timeout: float = 60.0) -> str:
        """Run ``command`` again until ``condition(stdout)`` holds (discovery takes a moment); its
        stdout. A run that hangs (``ros2 topic echo --once`` before its publisher is matched) is
        ended after 60 s and tried again, within ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                out = self.run(command, timeout=min(60.0, max(5.0, deadline - time.monotonic())), check=False).stdout
            except subprocess.TimeoutExpired as hung:
                out = hung.output.decode(errors="replace") if isinstance(hung.output, bytes) else hung.output or ""
            if condition(out) or time.monotonic() > deadline:
                assert condition(out), f"{command}:\n{out[-3000:]}\n{self.launch_logs()}"
                return out

    def launch_logs(self) -> str:
        """The last lines of every launch this shell started (what a failed wait was waiting on)."""
        return "\n".join(f"--- {log.name}:\n{log.read_text(errors='replace')[-3000:]}"
                         for log in sorted(self.cwd.glob("*.log")))

    def message(self, command: str, condition: Callable[[str], bool] = lambda o: True, timeout: float = 60.0) -> dict:
        """The first message ``ros2 topic echo --once`` prints (as YAML), once ``condition`` holds on
        the output; lines the tool adds about lost messages are left out."""
        out = self.until(command, lambda o: condition(o) and "---" in o, timeout)
        lines = [line for line in out.split("\n---")[0].splitlines()
                 if not line.startswith(("A message was lost", "\t"))]
        return yaml.safe_load("\n".join(lines))

    def start(self, command: str, log: Path) -> "Launched":
        """``command`` as a terminal runs it: its own process group, a terminal on its stdin (so
        ``ros2 launch`` is interactive, as in a shell), Ctrl-C's signals at their defaults, output
        to ``log``."""
        out = log.open("w")
        terminal, tty = pty.openpty()
        try:
            proc = subprocess.Popen(["bash", "-c", f"exec {command}"], env=self.env, cwd=self.cwd, stdin=tty,
                                    stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                                    preexec_fn=_interactive_signals)
        finally:
            os.close(tty)
        return Launched(proc, log, out, terminal)


def _interactive_signals() -> None:
    """In the child: SIGINT and SIGQUIT as an interactive shell gives them, whatever this test
    process inherited (a job started with ``&`` from a script ignores both, and ``ros2 launch``
    then leaves an ignored SIGINT ignored)."""
    for sig in (signal.SIGINT, signal.SIGQUIT):
        signal.signal(sig, signal.SIG_DFL)


class Launched:
    """A running ``ros2 launch`` (or ``ros2 run``) and its output."""

    def __init__(self, proc: subprocess.Popen, log: Path, out, terminal: int) -> None:
        self.proc, self.log, self._out, self._terminal = proc, log, out, terminal

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_for(self, pattern: str, timeout: float = 300.0, count: int = 1) -> re.Match:
        """The ``count``-th match of the regex ``pattern`` in the output, once it is there."""
        deadline = time.monotonic() + timeout
        while True:
            matches = list(re.finditer(pattern, self.text()))
            if len(matches) >= count:
                return matches[count - 1]
            assert self.proc.poll() is None, f"exited {self.proc.returncode} before {pattern!r}:\n{self.text()[-4000:]}"
            assert time.monotonic() < deadline, f"no {pattern!r} in {timeout:g} s:\n{self.text()[-4000:]}"
            time.sleep(0.2)

    def pid_of(self, process: str, count: int = 1) -> int:
        """The pid ``ros2 launch`` reports for ``process`` (e.g. ``planner-3``) at its ``count``-th start."""
        return int(self.wait_for(rf"\[INFO\] \[{process}\]: process started with pid \[(\d+)\]", count=count)[1])

    def interrupt(self, timeout: float = 60.0) -> int:
        """Ctrl-C as a terminal sends it: SIGINT to the whole process group; the exit code."""
        os.killpg(self.proc.pid, signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            left = subprocess.run(["ps", "-o", "pid,stat,etime,wchan:20,args", "--sid", str(self.proc.pid)],
                                  capture_output=True, text=True).stdout
            raise AssertionError(f"still running {timeout:g} s after SIGINT:\n{left}\n{self.text()[-4000:]}") from None

    def kill(self) -> None:
        """SIGKILL to the whole process group (the launch and every node), by its id."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=30)

    def close(self) -> None:
        """Ctrl-C, then SIGKILL to whatever of the session is left."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
        self.kill()
        self._out.close()
        os.close(self._terminal)


def _setup_env() -> dict[str, str]:
    """Run ``../shared/ros2/setup.sh`` for this checkout (once at a time, under a file lock) and
    return the environment its ``env.sh`` gives."""
    lock = ROOT / ".venv" / ".ros2tools.lock"
    with lock.open("w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        done = subprocess.run([str(SHARED_ROS2 / "setup.sh"), str(ROOT)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"../shared/ros2/setup.sh failed:\n{done.stdout[-3000:]}{done.stderr[-3000:]}"
    source = done.stdout.strip().splitlines()[-1]
    assert source.startswith("source "), done.stdout[-2000:]
    dump = subprocess.run(["bash", "-c", f"{source} >/dev/null && env -0"], capture_output=True, timeout=120,
                          env={k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")})
    assert dump.returncode == 0, dump.stderr
    env = dict(item.split("=", 1) for item in dump.stdout.decode().split("\0") if "=" in item)
    env["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]  # the test process's own (one per xdist worker)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture(scope="session")
def ros2_env() -> Iterator[dict[str, str]]:
    """The environment of a shell that sourced the real tools; skips when ../shared/ros2 is absent."""
    if not (SHARED_ROS2 / "setup.sh").is_file():
        why = f"no {SHARED_ROS2}/setup.sh beside the clone: the real ros2cli and ros2 launch are not here"
        print(f"SKIP: {why}")
        pytest.skip(why)
    env = _setup_env()
    yield env
    subprocess.run(["ros2", "daemon", "stop"], env=env, capture_output=True, timeout=60)


@pytest.fixture(scope="module")
def ros2(ros2_env, tmp_path_factory) -> Iterator[Ros2]:
    """A shell in a fresh folder outside the clone, its nodes keeping state under it."""
    cwd = tmp_path_factory.mktemp("ros2cli")
    shell = Ros2({**ros2_env, "UAV_FLEET_STATE_DIR": str(cwd / "state")}, cwd)
    yield shell
    shell.run("ros2 daemon stop", check=False)  # the next module's graph starts from a fresh daemon


@pytest.fixture
def page_commands() -> list[str]:
    """The command lines of docs/launch.md's ``bash`` blocks."""
    return doc_commands()
