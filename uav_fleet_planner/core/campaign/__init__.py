"""Persistent monitoring: campaigns of sorties that keep every sensor's buffer from overflowing.

ROS-free, on the planning core's API: :mod:`.network` (sensors in time), :mod:`.lookahead`
(the campaign planner) and :mod:`.order` (reading order), :mod:`.baselines`, :mod:`.sortie`,
:mod:`.run` (a whole campaign), :mod:`.live` (one flown by the node graph), :mod:`.fleet`,
:mod:`.plotting`, :mod:`.settings`. The names below are imported on first use (PEP 562), so
the planner node, which needs only the settings until a campaign starts, stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> the module (relative to this package) that defines it.
_EXPORTS = {
    "CampaignMetrics": ".run",
    "CampaignResult": ".run",
    "run_campaign": ".run",
    "CampaignSettings": ".settings",
    "Method": ".settings",
    "NetworkState": ".network",
    "SensorModel": ".network",
    "LiveCampaign": ".live",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    from .live import LiveCampaign as LiveCampaign
    from .network import NetworkState as NetworkState, SensorModel as SensorModel
    from .run import CampaignMetrics as CampaignMetrics, CampaignResult as CampaignResult, run_campaign as run_campaign
    from .settings import CampaignSettings as CampaignSettings, Method as Method


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
