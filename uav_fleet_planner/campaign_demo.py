"""``make campaign-demo``: a campaign of sorties through the whole graph, one process, simulated time.

Starts sim_clock, the planner in campaign mode, one sim uav_proxy per UAV and the coordinator
on one executor (:func:`.demo.mission_nodes`), and flies sortie after sortie until the
planner's ``fleet/campaign`` says the horizon is reached: after each sortie every UAV lands,
recharges for ``--recharge-s`` and takes off again from the dock with the look-ahead's next
plan. It prints one line per sortie (launch, sensors read, bytes lost so far) from the
coordinator's ledger and the campaign reports, and writes them to ``--out-dir``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node

from uav_fleet_msgs.msg import CampaignStatus, FleetPlan, MissionProgress, SensorState

from .demo import mission_nodes
from .nodes import interfaces as itf

#: Wall seconds of status silence before the coordinator drops a UAV: in one process the planning
#: of a sortie holds the executor, and every proxy with it, for a few seconds on a loaded machine.
SILENCE_S = 30.0


class CampaignRecorder(Node):
    """Keeps every campaign report, plan, and the first finished progress of each plan."""

    def __init__(self, **kwargs) -> None:
        super().__init__("campaign_recorder", **kwargs)
        self.reports: list[CampaignStatus] = []
        self.plans: list[FleetPlan] = []
        self.finished: dict[int, MissionProgress] = {}  # plan id -> the progress that finished it
        self.create_subscription(CampaignStatus, itf.FLEET_CAMPAIGN, self.reports.append, itf.LATCHED)
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.plans.append, itf.LATCHED)
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.on_progress, itf.LATCHED)

    def on_progress(self, msg: MissionProgress) -> None:
        if msg.finished:
            self.finished.setdefault(msg.plan_id, msg)

    @property
    def over(self) -> bool:
        """The planner has reported the campaign finished."""
        return bool(self.reports) and self.reports[-1].finished

    def sortie_progress(self) -> list[tuple[CampaignStatus, MissionProgress | None]]:
        """Per sortie flown: its launch report and the progress that finished it (its last plan's)."""
        launches = [r for r in self.reports if r.flying]
        ends = [r.plan_id for r in launches[1:]] + [2**32]
        return [(r, max(((pid, p) for pid, p in self.finished.items() if r.plan_id <= pid < end),
                        default=(0, None), key=lambda x: x[0])[1]) for r, end in zip(launches, ends)]

    def sortie_lines(self) -> list[str]:
        """One line per sortie flown: launch, sensors the ledger says it read, bytes lost after it."""
        lines = []
        for launch, progress in self.sortie_progress():
            landed = next((r for r in self.reports if not r.flying and r.sortie == launch.sortie + 1), None)
            read = sum(r.state == SensorState.COLLECTED for r in progress.sensors) if progress else 0
            lines.append(f"sortie {launch.sortie}: plan {launch.plan_id}, launch at {launch.launch_s:.0f} s, "
                         f"{read} sensors read, " + (f"{landed.bytes_lost / 1e6:.2f} MB lost so far" if landed
                                                     else "not landed"))
        return lines

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="make campaign-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="", help="scenario YAML (default: the built-in one)")
    parser.add_argument("--time-scale", type=float, default=300.0, help="simulated s per wall s")
    parser.add_argument("--horizon-s", type=float, default=12_000.0, help="sorties launch before this time")
    parser.add_argument("--recharge-s", type=float, default=1_800.0, help="on the dock between sorties (s)")
    parser.add_argument("--timeout-s", type=float, default=300.0, help="wall seconds before giving up")
    parser.add_argument("--out-dir", default="out/campaign_demo", help="where the sortie log goes")
    args = parser.parse_args(argv)

    rclpy.init()
    started = time.monotonic()
    try:
        context = rclpy.get_default_context()
        nodes = mission_nodes(context, args.scenario, args.time_scale, new_mission_id="campaign_demo",
                              planner_params={"campaign": True, "campaign_horizon_s": args.horizon_s,
                                              "recharge_s": args.recharge_s, "time_limit_s": 5.0},
                              coordinator_params={"status_timeout_s": SILENCE_S, "startup_timeout_s": SILENCE_S})
        recorder = CampaignRecorder(context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        for n in [*nodes, recorder]:
            executor.add_node(n)
        while time.monotonic() - started < args.timeout_s and not recorder.over:
            executor.spin_once(timeout_sec=0.05)
        lines = recorder.sortie_lines()
        last = recorder.reports[-1] if recorder.reports else None
    finally:
        rclpy.try_shutdown()
    if last is not None:
        lines.append(f"campaign {'finished' if last.finished else 'NOT finished'} after {last.sortie} sorties in "
                     f"{time.monotonic() - started:.1f} s wall (time scale {args.time_scale:g}): "
                     f"{last.bytes_collected / 1e6:.1f} MB collected, {last.bytes_lost / 1e6:.2f} MB lost to "
                     f"overflow ({last.overflow_events} events), {last.sensors_dead} sensors dead")
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sorties.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if last is not None and last.finished else 1


if __name__ == "__main__":
    sys.exit(main())
