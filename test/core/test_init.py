"""The curated core API: every listed name resolves, lazily."""

import subprocess
import sys

import uav_fleet_planner.core as core


def test_every_public_name_resolves():
    """Each name of ``__all__`` imports from ``uav_fleet_planner.core``."""
    for name in core.__all__:
        assert getattr(core, name) is not None
    assert {"Scenario", "plan_mission", "replan", "solve", "SearchSettings", "MaxRuntime"} <= set(core.__all__)


def test_importing_core_loads_neither_sklearn_nor_numba():
    """A light import (what the uav_proxy does) does not pay for the search's dependencies."""
    code = ("import sys, uav_fleet_planner.core, uav_fleet_planner.core.scenario; "
            "print(any(m.split('.')[0] in ('sklearn', 'numba') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
