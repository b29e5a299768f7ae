"""Persistent monitoring: campaigns of sorties that keep every sensor's buffer from overflowing.

ROS-free, on the planning core's API: :mod:`.network` (sensors in time), :mod:`.lookahead`
(the campaign planner), :mod:`.baselines`, :mod:`.sortie`, :mod:`.run`, :mod:`.fleet`,
:mod:`.plotting`.
"""

from .network import NetworkState as NetworkState, SensorModel as SensorModel
from .run import CampaignMetrics as CampaignMetrics, CampaignResult as CampaignResult, run_campaign as run_campaign
from .settings import CampaignSettings as CampaignSettings, Method as Method

__all__ = ["CampaignMetrics", "CampaignResult", "CampaignSettings", "Method", "NetworkState", "SensorModel",
           "run_campaign"]
