"""Persistent monitoring: campaigns of sorties that keep every sensor's buffer from overflowing.

ROS-free, on the planning core's API: :mod:`.network` (sensors in time), :mod:`.lookahead`
(the campaign planner) and :mod:`.order` (reading order), :mod:`.baselines`, :mod:`.sortie`,
:mod:`.run` (a whole campaign), :mod:`.live` (one flown by the node graph), :mod:`.fleet`,
:mod:`.plotting`, :mod:`.settings`.
"""

from .live import LiveCampaign as LiveCampaign
from .network import NetworkState as NetworkState, SensorModel as SensorModel
from .run import CampaignMetrics as CampaignMetrics, CampaignResult as CampaignResult, run_campaign as run_campaign
from .settings import CampaignSettings as CampaignSettings, Method as Method

__all__ = ["CampaignMetrics", "CampaignResult", "CampaignSettings", "LiveCampaign", "Method", "NetworkState",
           "SensorModel", "run_campaign"]
