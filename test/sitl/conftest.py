"""ArduCopter SITL for the ``sitl`` tests: find the binary, run instances, stop them by PID.

The binary: ``$ARDUPILOT_SITL``, else ``../shared/sitl/arducopter`` beside the clone, else the
tests skip, printing why. Its defaults file: ``$ARDUPILOT_SITL_DEFAULTS``, else ``copter.parm``
beside the binary. Each instance runs in its own temporary directory (it writes eeprom.bin and
logs/ into its cwd) and listens on TCP 5760 + 10 i (SERIAL0, the proxy) and 5762 + 10 i
(SERIAL1, the test's own ground-station link). Run inside scripts/loopback.sh's loopback-only
namespace like every test; an instance is stopped by its PID (never by name).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: SITL speed-up used by the tests (2 cores shared by everything: 4 per vehicle still keeps up).
SPEEDUP = float(os.environ.get("SITL_SPEEDUP", "4"))


def sitl_binary() -> tuple[Path | None, str]:
    """The arducopter binary, or None and the reason none was found."""
    env = os.environ.get("ARDUPILOT_SITL")
    if env:
        p = Path(env)
        return (p, "") if p.is_file() and os.access(p, os.X_OK) else (None, f"ARDUPILOT_SITL={env} is not an executable")
    p = ROOT.parent / "shared" / "sitl" / "arducopter"
    if p.is_file() and os.access(p, os.X_OK):
        return p, ""
    return None, f"no ArduCopter SITL: set ARDUPILOT_SITL or put the binary at {p}"


class Sitl:
    """One ArduCopter SITL process (instance ``instance``, system id ``sysid``)."""

    def __init__(self, binary: Path, instance: int, sysid: int, home: tuple[float, float, float], workdir: Path,
                 speedup: float = SPEEDUP, params: dict[str, float] | None = None, netns: str | None = None):
        self.instance, self.sysid, self.home, self.speedup = instance, sysid, home, speedup
        self.workdir = workdir
        workdir.mkdir(parents=True, exist_ok=True)
        defaults = Path(os.environ.get("ARDUPILOT_SITL_DEFAULTS", binary.parent / "copter.parm"))
        files = [str(defaults)] if defaults.is_file() else []
        if params:
            extra = workdir / "extra.parm"
            extra.write_text("".join(f"{k} {v}\n" for k, v in params.items()))
            files.append(str(extra))
        cmd = [str(binary), "-S", "--model", "+", "--speedup", f"{speedup:g}", "-I", str(instance),
               "--sysid", str(sysid), "--home", f"{home[0]:.7f},{home[1]:.7f},{home[2]:g},0"]
        if files:
            cmd += ["--defaults", ",".join(files)]
        if netns:
            cmd = ["ip", "netns", "exec", netns, *cmd]
        self.command = cmd
        self.log = open(workdir / "sitl.log", "wb")
        self.proc = subprocess.Popen(cmd, cwd=workdir, stdout=self.log, stderr=subprocess.STDOUT)
        self.started = time.monotonic()

    @property
    def port(self) -> int:
        """SERIAL0, for the proxy."""
        return 5760 + 10 * self.instance

    @property
    def gcs_port(self) -> int:
        """SERIAL1, for a second ground station (the test's checks)."""
        return 5762 + 10 * self.instance

    def kill(self) -> None:
        """Stop it at once (SIGKILL, by PID): a vehicle that vanishes mid-flight."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.kill()
        self.log.close()


@pytest.fixture
def arducopter() -> Path:
    """The SITL binary; skips the test, printing why, when there is none."""
    binary, why = sitl_binary()
    if binary is None:
        print(f"SKIP: {why}")
        pytest.skip(why)
    return binary


@pytest.fixture
def sitl(tmp_path):
    """Factory ``sitl(instance, sysid, home, **kw)`` -> :class:`Sitl`; skips when no binary exists."""
    binary, why = sitl_binary()
    if binary is None:
        print(f"SKIP: {why}")
        pytest.skip(why)
    made: list[Sitl] = []

    def make(instance: int, sysid: int, home: tuple[float, float, float], **kw) -> Sitl:
        made.append(Sitl(binary, instance, sysid, home, tmp_path / f"sitl{instance}", **kw))
        return made[-1]

    yield make
    for s in made:
        s.stop()
