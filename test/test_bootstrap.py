"""scripts/bootstrap.sh refuses at once, naming what is missing, before touching anything."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ["bash", "dirname", "cat", "sha256sum", "cut", "grep", "env"]


def _bin(tmp_path: Path, python_version: str | None, with_cmake: bool) -> Path:
    """A PATH directory holding the basic tools, a python3 of the given version, maybe cmake."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in TOOLS:
        os.symlink(shutil.which(tool), bin_dir / tool)
    if python_version == "real":
        os.symlink(sys.executable, bin_dir / "python3")
    elif python_version:
        fake = bin_dir / "python3"
        fake.write_text(f"#!/bin/sh\necho {python_version}\n")
        fake.chmod(0o755)
    if with_cmake:
        os.symlink(shutil.which("cmake"), bin_dir / "cmake")
    return bin_dir


def _bootstrap(bin_dir: Path) -> subprocess.CompletedProcess:
    env = {"PATH": str(bin_dir), "HOME": os.environ.get("HOME", "/tmp")}
    return subprocess.run([str(bin_dir / "bash"), str(ROOT / "scripts" / "bootstrap.sh")], env=env,
                          capture_output=True, text=True, timeout=30)


def test_other_python_without_system_jazzy_is_refused(tmp_path: Path) -> None:
    result = _bootstrap(_bin(tmp_path, "3.12", with_cmake=True))
    assert result.returncode != 0
    assert "CPython 3.11" in result.stderr and "python3.11" in result.stderr


def test_missing_cmake_is_named_with_its_package(tmp_path: Path) -> None:
    result = _bootstrap(_bin(tmp_path, "real", with_cmake=False))
    assert result.returncode != 0
    assert "'cmake' not found" in result.stderr and "apt-get install cmake" in result.stderr
