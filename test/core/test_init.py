"""The curated core API: every listed name resolves, lazily."""

import subprocess
import sys

import uav_fleet_planner.core as core


def test_every_public_name_resolves():
    """Each name of ``__all__`` imports from ``uav_fleet_planner.core``."""
    for name in core.__all__:
        assert getattr(core, name) is not None
    assert {"Scenario", "plan_mission", "replan", "solve", "SearchSettings", "MaxRuntime"} <= set(core.__all__)


def test_importing_core_loads_neither_sklearn_nor_numba_nor_scipy():
    """A light import (what the uav_proxy, sim_clock, recorder and web_view do: a scenario, a plan,
    a vehicle) does not pay for the search's dependencies, nor for the detour matrix's scipy."""
    code = ("import sys, uav_fleet_planner.core, uav_fleet_planner.core.scenario, uav_fleet_planner.core.plan, "
            "uav_fleet_planner.core.vehicle; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'sklearn', 'numba', 'scipy'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
