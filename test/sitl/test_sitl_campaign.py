"""A field day on the real autopilot: a campaign of three sorties flown by two ArduCopter 4.5.6 SITL
vehicles (see conftest.py for the binary), planner in campaign mode, coordinator, one uav_proxy
per vehicle (backend mavlink, TCP SERIAL0); the test watches each vehicle on its own SERIAL1 link.

- sortie 0: both fly. uav_1's battery is then swapped: its SITL process is stopped and started
  again in the same folder (same eeprom.bin), a new boot; uav_2 stays on the dock "charging":
  SITL's battery does not charge, so its proxy's ``turnaround_battery_pct`` is below its battery.
- sortie 1: uav_2's SITL is killed mid-flight -> LOST, dropped, re-plan, uav_1 finishes. Then
  uav_1's proxy is restarted (it carries on from its mission store) and the operator confirms
  uav_1's swap on ``~/confirm_swap``.
- sortie 2: planned for whoever is ready (uav_1; uav_2 stays dropped).

Checked: every sortie ends with each sensor collected once or abandoned with a reason; each read's
time in the ledger lies within a few seconds of its vehicle's MISSION_ITEM_REACHED for that
waypoint (the hover's end, as the vehicle said it, on the test's own link); the campaign's bytes
lost equal a replay, written here from the scenario, of the ledger's reads.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import pytest
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from uav_fleet_msgs.msg import CampaignStatus, MissionProgress, SensorState, UavStatus
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.demo import MissionRecorder
from uav_fleet_planner.mavlink.link import MavLink
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode

pytestmark = pytest.mark.sitl
SCENARIO_FILE = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "sitl_campaign.yaml"
RECHARGE_S = 5.0
#: a read in the ledger within this many seconds of its vehicle's MISSION_ITEM_REACHED
READ_TOLERANCE_S = 3.0
FLYING = (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE, UavStatus.COLLECTING)


class Field:
    """The graph, the vehicles and what the test saw of them."""

    def __init__(self, ros_graph, sitl):
        self.graph, self.sitl = ros_graph, sitl
        self.scenario = load_scenario(SCENARIO_FILE)
        self.uav_ids = [u.id for u in self.scenario.uavs]
        lat, lon = self.scenario.to_geodetic(self.scenario.dock_x, self.scenario.dock_y)
        self.home = (lat, lon, self.scenario.origin_alt)
        self.vehicles = {u: sitl(i, i + 1, self.home) for i, u in enumerate(self.uav_ids)}
        ctx = ros_graph.context
        common = [Parameter("scenario_file", value=str(SCENARIO_FILE))]
        self.recorder = ros_graph.add(MissionRecorder(self.uav_ids, context=ctx))
        self.statuses: dict[str, list[UavStatus]] = {u: [] for u in self.uav_ids}
        for u in self.uav_ids:
            self.recorder.create_subscription(UavStatus, itf.uav_topic(u, "status"), self.statuses[u].append,
                                              itf.STREAM)
        self.progress: list[MissionProgress] = []
        self.recorder.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.progress.append, itf.LATCHED)
        self.campaign: list[CampaignStatus] = []
        self.recorder.create_subscription(CampaignStatus, itf.FLEET_CAMPAIGN, self.campaign.append, itf.LATCHED)
        #: per vehicle, each MISSION_ITEM_REACHED its own link got: (seq, epoch time of arrival)
        self.reached: dict[str, list[tuple[int, float]]] = {u: [] for u in self.uav_ids}
        # uav_2 "charges" on the dock: ready again at any battery it lands with
        ready_pct = {"uav_1": 95.0, "uav_2": 20.0}
        self.proxy_params = {u: [*common, Parameter("uav_id", value=u), Parameter("backend", value="mavlink"),
                                 Parameter("connection", value=f"tcp:127.0.0.1:{self.vehicles[u].port}"),
                                 Parameter("target_system", value=i + 1),
                                 Parameter("battery_capacity_s", value=360.0),
                                 Parameter("turnaround_battery_pct", value=ready_pct[u])]
                             for i, u in enumerate(self.uav_ids)}
        self.proxies = {u: ros_graph.add(UavProxyNode(context=ctx, namespace=u, parameter_overrides=self.proxy_params[u]))
                        for u in self.uav_ids}
        self.coordinator = ros_graph.add(CoordinatorNode(context=ctx, parameter_overrides=[
            *common, Parameter("status_timeout_s", value=5.0)]))
        self.planner = ros_graph.add(PlannerNode(context=ctx, parameter_overrides=[
            *common, Parameter("time_limit_s", value=2.0), Parameter("replan_time_limit_s", value=0.5),
            Parameter("replan_margin_s", value=20.0), Parameter("campaign", value=True),
            Parameter("campaign_horizon_s", value=1e6), Parameter("recharge_s", value=RECHARGE_S)]))
        self.t0 = time.monotonic()
        self._subscriptions = contextlib.ExitStack()
        self.links = {u: self._watch(u) for u in self.uav_ids}

    def _watch(self, uav_id: str) -> MavLink:
        """The test's ground station on the vehicle's SERIAL1 (listening once the proxy's SERIAL0
        client let the SITL boot), noting every MISSION_ITEM_REACHED; it reconnects by itself when
        the SITL is started again."""
        v = self.vehicles[uav_id]
        link = None

        def connected() -> bool:
            nonlocal link
            try:
                link = MavLink(f"tcp:127.0.0.1:{v.gcs_port}", target_system=v.sysid, source_system=250)
            except OSError:
                return False
            return True

        assert self.graph.spin_until(connected, 30), f"no SERIAL1 on {v.gcs_port}"
        sub = self._subscriptions.enter_context(link.subscribe(["MISSION_ITEM_REACHED"]))  # for the whole test
        self.recorder.create_timer(0.02, lambda: self._drain(uav_id, sub))
        return link

    def _drain(self, uav_id: str, sub) -> None:
        while (msg := sub.get(0.0)) is not None:
            self.reached[uav_id].append((msg.seq, time.time()))

    def launches(self) -> list[CampaignStatus]:
        """The first CampaignStatus of each sortie under way."""
        seen: dict[int, CampaignStatus] = {}
        for c in self.campaign:
            if c.flying:
                seen.setdefault(c.sortie, c)
        return [seen[k] for k in sorted(seen)]

    def last(self, uav_id: str) -> UavStatus | None:
        return self.statuses[uav_id][-1] if self.statuses[uav_id] else None

    def landed_in(self, uav_id: str, plan_id: int) -> bool:
        s = self.last(uav_id)
        return s is not None and s.state == UavStatus.LANDED and s.plan_id >= plan_id and any(
            x.state in FLYING and x.plan_id >= plan_id for x in self.statuses[uav_id])

    def sortie_result(self, first_plan: int) -> MissionProgress | None:
        """The first finished ledger of the sortie whose first plan is ``first_plan`` (what the
        planner's campaign applied)."""
        return next((p for p in self.progress if p.finished and p.plan_id >= first_plan), None)

    def swap(self, uav_id: str) -> None:
        """The battery swap: the SITL process stopped, then started again in its folder."""
        i = self.uav_ids.index(uav_id)
        self.vehicles[uav_id].stop()
        assert self.graph.spin_until(lambda: "no HEARTBEAT" in self.last(uav_id).detail, 15), self.last(uav_id)
        self.vehicles[uav_id] = self.sitl(i, i + 1, self.home)

    def restart_proxy(self, uav_id: str) -> None:
        self.graph.remove(self.proxies[uav_id])
        self.proxies[uav_id] = self.graph.add(UavProxyNode(context=self.graph.context, namespace=uav_id,
                                                           parameter_overrides=self.proxy_params[uav_id]))

    def confirm_swap(self, uav_id: str) -> Trigger.Response:
        client = self.recorder.create_client(Trigger, f"/{uav_id}/uav_proxy/confirm_swap")
        assert self.graph.spin_until(lambda: client.service_is_ready(), 10), "no confirm_swap service"
        future = client.call_async(Trigger.Request())
        assert self.graph.spin_until(future.done, 10)
        return future.result()

    def close(self) -> None:
        self._subscriptions.close()
        for link in self.links.values():
            link.close()


def check_sortie(f: Field, result: MissionProgress) -> None:
    """Every sensor collected once (by one UAV) or abandoned with a reason."""
    assert result.pending == 0 and result.assigned == 0, result
    assert sorted(r.sensor_id for r in result.sensors) == sorted(s.id for s in f.scenario.sensors)
    for r in result.sensors:
        assert r.state in (SensorState.COLLECTED, SensorState.ABANDONED), r
        assert r.state == SensorState.COLLECTED and r.uav_id and r.read_s >= 0 or r.reason, r


def check_read_times(f: Field, result: MissionProgress, plans: list) -> list[float]:
    """Each read in the ledger lies within READ_TOLERANCE_S of its vehicle's MISSION_ITEM_REACHED
    for the waypoint that read it (item 2 + its index: after home and the take-off), in one of the
    sortie's routes; returns the differences."""
    gaps = []
    for r in result.sensors:
        if r.state != SensorState.COLLECTED:
            continue
        seqs = {2 + i for p in plans for route in p.routes if route.uav_id == r.uav_id
                for i, w in enumerate(route.waypoints) if r.sensor_id in w.sensor_ids}
        near = [abs(t - r.read_s) for seq, t in f.reached[r.uav_id] if seq in seqs]
        assert near and min(near) <= READ_TOLERANCE_S, (r, seqs, f.reached[r.uav_id])
        gaps.append(min(near))
    return gaps


def replay_bytes_lost(f: Field, reads: list[tuple[int, float, float]], until_s: float) -> float:
    """Bytes lost to full buffers, replayed from the scenario: each buffer starts at
    ``buffer_fill``, fills at ``data_rate_Bps`` up to ``buffer_bytes`` (the rest lost), and a
    read (sensor, campaign time, bytes reported) empties it by at most those bytes."""
    lost = 0.0
    for s in f.scenario.sensors:
        level, t = s.buffer_bytes * s.buffer_fill, 0.0
        for _, read_t, data in sorted((r for r in reads if r[0] == s.id), key=lambda r: r[1]) + [(s.id, until_s, 0.0)]:
            level += s.data_rate_Bps * (read_t - t)
            lost += max(level - s.buffer_bytes, 0.0)
            level = min(level, s.buffer_bytes) - min(min(level, s.buffer_bytes), data)
            t = read_t
    return lost


def test_a_campaign_of_three_sorties_swaps_charges_loses_a_vehicle_and_restarts_a_proxy(ros_graph, sitl):
    f = Field(ros_graph, sitl)
    spin = ros_graph.spin_until
    try:
        # sortie 0: both fly and land; uav_1's battery is swapped
        assert spin(lambda: len(f.launches()) >= 1, 30), f.campaign
        s0 = f.launches()[0].plan_id
        assert spin(lambda: f.landed_in("uav_1", s0), 240), [(s.state, s.detail) for s in f.statuses["uav_1"][-3:]]
        f.swap("uav_1")
        assert spin(lambda: f.sortie_result(s0) is not None, 240), f.progress[-1:]

        # sortie 1: uav_2 ready at once, uav_1 after its new boot; uav_2 killed mid-flight
        assert spin(lambda: len(f.launches()) >= 2, 60), f.campaign
        s1 = f.launches()[1].plan_id
        assert spin(lambda: f.last("uav_2").state == UavStatus.COLLECTING and f.last("uav_2").plan_id >= s1, 240), \
            [(s.state, s.detail) for s in f.statuses["uav_2"][-3:]]
        f.vehicles["uav_2"].kill()
        assert spin(lambda: f.last("uav_2").state == UavStatus.LOST, 15), f.last("uav_2")
        assert spin(lambda: f.sortie_result(s1) is not None, 300), f.progress[-1:]
        assert "uav_2" in f.sortie_result(s1).dropped_uavs
        assert any("swapped: it booted again" in s.detail for s in f.statuses["uav_1"] if s.plan_id >= s1)
        assert any(p.plan_id > s1 for p in f.recorder.plans), "no re-plan after uav_2 was lost"

        # between sorties: uav_1's proxy restarted (from its store), then the operator confirms its swap
        f.restart_proxy("uav_1")
        assert spin(lambda: f.last("uav_1").state in (UavStatus.LANDED, UavStatus.IDLE)
                    and "turnaround" in f.last("uav_1").detail, 30), f.last("uav_1")
        assert f.proxies["uav_1"].backend.sortie >= 1  # its sortie count, from the store
        answer = f.confirm_swap("uav_1")
        assert answer.success and answer.message == "uav_1: battery swap confirmed", answer

        # sortie 2: uav_1 alone
        assert spin(lambda: len(f.launches()) >= 3, 60), f.campaign
        s2 = f.launches()[2].plan_id
        assert spin(lambda: f.sortie_result(s2) is not None, 300), f.progress[-1:]
        assert f.proxies["uav_1"].backend.sortie == 2
        assert spin(lambda: [c for c in f.campaign if c.sortie == 3 and not c.flying], 10), f.campaign[-1:]
        landed = [c for c in f.campaign if c.sortie == 3 and not c.flying][0]
        s2_plans = [p for p in f.recorder.plans if p.plan_id >= s2]
        assert all(not r.waypoints for p in s2_plans for r in p.routes if r.uav_id == "uav_2")

        # checks: each sortie's ledger, read times against the vehicles', bytes lost against a replay
        origin = f.planner.store.get("campaign_origin_s")
        reads, gaps = [], []
        for first, nxt in ((s0, s1), (s1, s2), (s2, None)):
            result = f.sortie_result(first)
            check_sortie(f, result)
            plans = [p for p in f.recorder.plans if p.plan_id >= first and (nxt is None or p.plan_id < nxt)]
            gaps += check_read_times(f, result, plans)
            reads += [(r.sensor_id, r.read_s - origin, r.data_bytes) for r in result.sensors
                      if r.state == SensorState.COLLECTED]
        assert all(d >= 0 for _, _, d in reads), reads  # every read carries the bytes its UAV reported
        lost = replay_bytes_lost(f, reads, landed.launch_s - RECHARGE_S)
        assert lost > 0 and landed.bytes_lost == pytest.approx(lost, rel=1e-6, abs=1e-3), (landed.bytes_lost, lost)
        print(f"\nSITL x{f.vehicles['uav_1'].speedup:g} campaign: 3 sorties in {time.monotonic() - f.t0:.0f} s wall, "
              f"{len(reads)} reads, read time vs MISSION_ITEM_REACHED max {max(gaps):.2f} s, mean "
              f"{sum(gaps) / len(gaps):.2f} s; bytes lost {landed.bytes_lost:.0f} (replay {lost:.0f})")
    finally:
        f.close()
