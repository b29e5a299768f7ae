"""ROS-free planning core: scenario, collection points, grouping, DE search, metrics.

The names users need are re-exported here (``from uav_fleet_planner.core import Scenario,
plan_mission``) and imported on first use (PEP 562), so that importing one light module, as
the uav_proxy does, does not load scikit-learn or numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> the module (relative to this package) that defines it.
_EXPORTS = {
    "Scenario": ".scenario",
    "ScenarioError": ".scenario",
    "load_scenario": ".scenario",
    "PlannerSettings": ".pipeline",
    "plan_mission": ".pipeline",
    "replan": ".replan",
    "Plan": ".plan",
    "Problem": ".problem",
    "check_routes": ".problem",
    "SearchSettings": ".search.settings",
    "Mode": ".search.settings",
    "Algorithm": ".search.settings",
    "solve": ".search",
    "StoppingCriterion": ".stop",
    "MaxIterations": ".stop",
    "MaxRuntime": ".stop",
    "NoImprovement": ".stop",
    "FirstOf": ".stop",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    from .pipeline import PlannerSettings as PlannerSettings, plan_mission as plan_mission
    from .plan import Plan as Plan
    from .problem import Problem as Problem, check_routes as check_routes
    from .replan import replan as replan
    from .scenario import Scenario as Scenario, ScenarioError as ScenarioError, load_scenario as load_scenario
    from .search import solve as solve
    from .search.settings import Algorithm as Algorithm, Mode as Mode, SearchSettings as SearchSettings
    from .stop import (
        FirstOf as FirstOf,
        MaxIterations as MaxIterations,
        MaxRuntime as MaxRuntime,
        NoImprovement as NoImprovement,
        StoppingCriterion as StoppingCriterion,
    )


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
