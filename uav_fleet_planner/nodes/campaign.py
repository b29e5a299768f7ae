"""The planner's campaign mode: sortie after sortie, from the coordinator's ledger and the sensor model.

The planner declares :data:`PARAMETERS` with its own. With ``campaign`` true, :class:`CampaignRunner` (held by the planner)
plans every sortie with the look-ahead (:mod:`..core.campaign.live`) instead of the one-mission
pipeline. When ``fleet/progress`` reports the sortie finished (every UAV landed or dropped),
the sensors the ledger marks collected are read in the sensor model at the times the ledger
recorded, with the bytes the UAVs reported (the buffer at the read when no upload report came),
and the next sortie launches ``recharge_s`` after that landing, from the dock, with the UAVs
not dropped, until ``campaign_horizon_s``. ``fleet/campaign`` (latched, CampaignStatus)
reports the sortie, the bytes collected and lost so far, the age violations and the next launch; times are
seconds since the first launch. The campaign's state is committed to the planner's mission
store before anything is published, so a restarted planner carries on.
"""

from __future__ import annotations

import math

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from uav_fleet_msgs.msg import CampaignStatus, MissionProgress, SensorState as SensorStateMsg

from ..core.campaign.live import LedgerRead, LiveCampaign
from ..core.campaign.settings import CampaignSettings
from ..core.scenario import Scenario
from ..mission_store import MissionStore
from . import interfaces as itf
from .parameters import Param

_DEFAULT = CampaignSettings()

PARAMETERS = (
    Param("campaign", False, "Fly sortie after sortie (a campaign) instead of one mission"),
    Param("campaign_horizon_s", _DEFAULT.horizon_s, "Campaign: sorties launch before this time (s)", 1.0, 1e9),
    Param("recharge_s", _DEFAULT.recharge_s, "Campaign: on the dock between the last landing and the next "
          "take-off (s)", 0.0, 1e7),
    Param("fill_cycles", _DEFAULT.fill_cycles, "Campaign: a sensor without data_rate_Bps fills its buffer in "
          "this many read cycles", 1e-3, 1e6),
    Param("energy_drain_per_h", _DEFAULT.energy_drain_per_h, "Campaign: battery share a sensor without "
          "energy_drain_per_h uses per hour", 0.0, 1.0),
)


class CampaignRunner:
    """The campaign of one planner node: when to launch, what the last sortie read, what to report."""

    def __init__(self, node: Node, store: MissionStore, scenario: Scenario, publish_plan) -> None:
        p = node.get_parameter
        settings = CampaignSettings(
            horizon_s=float(p("campaign_horizon_s").value), recharge_s=float(p("recharge_s").value),
            fill_cycles=float(p("fill_cycles").value), energy_drain_per_h=float(p("energy_drain_per_h").value),
            seed=int(p("seed").value))
        self.node, self.store, self.publish_plan = node, store, publish_plan
        saved = store.get("campaign")
        self.campaign = (LiveCampaign.start(scenario, settings) if saved is None
                         else LiveCampaign.from_json(scenario, settings, saved))
        if saved is not None:
            node.get_logger().info(f"resumed the campaign at sortie {self.campaign.sortie}")
        self.dropped: set[str] = set()
        self.status_pub = node.create_publisher(CampaignStatus, itf.FLEET_CAMPAIGN, itf.LATCHED)
        node.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.on_progress, itf.LATCHED)
        node.create_timer(0.1, self.launch_when_due, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @classmethod
    def attach(cls, node: Node, store: MissionStore, scenario: Scenario, publish_plan) -> CampaignRunner | None:
        """A runner when the node's (declared) ``campaign`` parameter is true, else None."""
        return cls(node, store, scenario, publish_plan) if node.get_parameter("campaign").value else None

    @property
    def scenario(self) -> Scenario:
        """The network as it stood at the latest launch, UAVs on the dock after the first sortie."""
        return self.campaign.current

    def time_s(self) -> float:
        """Seconds since the campaign's first launch (kept in the store)."""
        now = self.node.get_clock().now().nanoseconds * 1e-9
        origin = self.store.get("campaign_origin_s")
        if origin is None:
            origin = now
            self.store.put("campaign_origin_s", origin)
        return now - origin

    def launch_when_due(self) -> None:
        """Plan and publish the next sortie once its launch time has come."""
        c = self.campaign
        if c.flying or c.finished or self.node.get_clock().now().nanoseconds == 0:  # no /clock yet
            return
        now = self.time_s()
        if now < c.next_launch_s:
            return
        uav_ids = [u.id for u in c.scenario.uavs if u.id not in self.dropped]
        if not uav_ids:
            self.node.get_logger().error(f"campaign: every UAV has dropped out; the campaign ends at sortie {c.sortie}")
            c.next_launch_s = math.inf
            self.store.put("campaign", c.to_json())
            self.publish_status()
            return
        plan = c.plan_sortie(now, self.store.next_plan_id(), uav_ids)
        with self.store.transaction():
            self.store.put("campaign", c.to_json())
            self.store.put("sortie_plan_id", plan.plan_id)
        self.node.get_logger().info(f"campaign: sortie {c.sortie} launches at {now:.0f} s (plan {plan.plan_id})")
        self.publish_plan(plan)
        self.publish_status()

    def on_progress(self, msg: MissionProgress) -> None:
        """The sortie is over when the coordinator finishes it: read its collected sensors in the model."""
        self.dropped = set(msg.dropped_uavs)
        c = self.campaign
        if not (c.flying and msg.finished and msg.plan_id >= self.store.get("sortie_plan_id", 0)):
            return
        now, origin = self.time_s(), self.store.get("campaign_origin_s", 0.0)
        collected = [LedgerRead(r.sensor_id, r.read_s - origin if r.read_s >= 0 else now,
                                r.data_bytes if r.data_bytes >= 0 else None)
                     for r in msg.sensors if r.state == SensorStateMsg.COLLECTED]
        c.sortie_done(collected, now)
        self.store.put("campaign", c.to_json())
        r = c.report()
        self.node.get_logger().info(
            f"campaign: sortie {c.sortie - 1} landed, {len(collected)} sensors read, {r.bytes_lost:.0f} bytes lost "
            "so far" + ("; campaign over" if r.finished else f"; next launch at {r.launch_s:.0f} s"))
        if r.age_violations:
            stale = c.stale()
            named = "; ".join(f"sensor {sid}: {why}" for sid, why in list(stale.items())[:5])
            self.node.get_logger().warning(f"campaign: {r.age_violations} age violations so far; not kept fresh: "
                                           f"{named}" + (" and more" if len(stale) > 5 else ""))
        self.publish_status()

    def publish_status(self) -> None:
        """The campaign's state on ``fleet/campaign``."""
        r = self.campaign.report()
        self.status_pub.publish(CampaignStatus(
            header=itf.header(self.node.get_clock().now().to_msg()), sortie=r.sortie, flying=r.flying,
            plan_id=int(self.store.get("sortie_plan_id", 0)), launch_s=r.launch_s, bytes_collected=r.bytes_collected,
            bytes_lost=r.bytes_lost, overflow_events=r.overflow_events, sensors_dead=r.sensors_dead,
            age_violations=r.age_violations, sensors_stale=r.sensors_stale, finished=r.finished))
