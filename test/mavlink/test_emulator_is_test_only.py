"""The vehicle emulator is a test double: no runtime module imports ``uav_fleet_planner.testing``."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import uav_fleet_planner

PACKAGE = Path(uav_fleet_planner.__file__).parent
TESTING = "uav_fleet_planner.testing"


def _module(path: Path) -> str:
    return ".".join(("uav_fleet_planner", *path.relative_to(PACKAGE).with_suffix("").parts))


def _imports(source: str, module: str, is_package: bool = False) -> set[str]:
    """The absolute names of what ``module`` (its ``source``) imports, relative imports resolved."""
    package = module if is_package else module.rsplit(".", 1)[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package if node.level else ""
            stem = ".".join(p for p in (base, node.module or "") if p)
            names.add(stem)
            names.update(f"{stem}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and TESTING in node.value:
            names.add(node.value)  # importlib.import_module("uav_fleet_planner.testing...")
    return names


def test_no_runtime_module_imports_the_testing_package() -> None:
    runtime = [p for p in PACKAGE.rglob("*.py") if p.relative_to(PACKAGE).parts[0] != "testing"]
    assert {p.relative_to(PACKAGE).parts[0] for p in runtime} >= {"nodes", "backends", "mavlink", "core", "fleet", "cli"}
    offenders = {str(p.relative_to(PACKAGE)): sorted(n for n in _imports(p.read_text(), _module(p),
                                                                          p.name == "__init__.py")
                                                     if n.startswith(TESTING)) for p in runtime}
    assert not {k: v for k, v in offenders.items() if v}


def test_the_import_check_sees_every_way_of_importing_the_emulator() -> None:
    for source in ("from ..testing.emulator import VehicleEmulator", "from .. import testing",
                   "import uav_fleet_planner.testing.emulator", "from uav_fleet_planner.testing import emulator",
                   "importlib.import_module('uav_fleet_planner.testing.emulator')"):
        assert any(n.startswith(TESTING) for n in _imports(source, "uav_fleet_planner.nodes.uav_proxy")), source
    assert not any(n.startswith(TESTING) for n in _imports("from ..mavlink import mavutil",
                                                           "uav_fleet_planner.backends.mavlink"))


@pytest.mark.slow  # a fresh interpreter
def test_the_backends_and_the_fleet_load_without_the_emulator() -> None:
    code = ("import sys, uav_fleet_planner.backends.mavlink, uav_fleet_planner.backends.session, "
            "uav_fleet_planner.backends.factory, uav_fleet_planner.fleet.description; "
            f"print(sorted(m for m in sys.modules if m.startswith({TESTING!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
