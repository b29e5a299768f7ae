"""``python -m uav_fleet_planner.demo`` in a shell that has not sourced the build: one line, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_demo_without_the_environment_says_what_to_source() -> None:
    bare = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}  # nothing sourced
    run = subprocess.run([sys.executable, "-m", "uav_fleet_planner.demo"], cwd=ROOT, env=bare,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    assert "not sourced (No module named " in lines[0] and "source install/setup.bash" in lines[0]
