"""Print the node graph's re-plan latency at scale: a UAV reports FAILED -> the new plan on fleet/plan.

Starts the installed planner and coordinator of the fleet description as separate processes on
the bench's scale scenario (``bench.scale.large_scenario``: ``--sensors`` sensors, ``--uavs``
UAVs, saved as YAML) on wall time, with the planner's default ``replan_time_limit_s`` (or ``--limit``). This process stands in for
the uav_proxy processes (one proxy process per UAV is too heavy for this 2-core machine): one
node publishes every UAV's status on its ``<uav>/status`` topic at 10 Hz, as a sim proxy does
(EN_ROUTE at its start, full battery, the plan it was last sent, waypoint 0). Once plan 0 is
out it fails one UAV at a time (its status turns FAILED) and takes the wall time from the
publication of that first FAILED status to the arrival of the next plan on ``fleet/plan``, then
lets the graph settle before the next failure. Prints each failure with the planner's own
breakdown (request checks, re-plan, publish, from its log), the median and max, and the load.
Run it on loopback: ``scripts/loopback.sh python scripts/replan_latency.py``.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from uav_fleet_msgs.msg import FleetPlan, UavStatus
from uav_fleet_planner.bench.scale import large_scenario
from uav_fleet_planner.core.scenario import save_scenario
from uav_fleet_planner.fleet.description import FleetArgs, fleet_nodes, fleet_scenario, fleet_scenario_file
from uav_fleet_planner.fleet.runner import command
from uav_fleet_planner.nodes import interfaces as itf

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SERVED = re.compile(r"re-plan (\d+) served in ([\d.]+) s: request checks ([\d.]+) s, re-plan ([\d.]+) s, "
                    r"store and fleet/plan ([\d.]+) s, routes, network, markers ([\d.]+) s")


def fleet_commands(scenario_file: Path, state_dir: str, seed: int, generations: int, first_limit: float,
                   limit: float) -> dict[str, list[str]]:
    """The command of the fleet description's planner and coordinator (no proxies, no sim_clock:
    wall time), by executable."""
    args = FleetArgs(scenario_file=str(scenario_file), seed=seed, mission_id="replan_latency", new_mission=True,
                     state_dir=state_dir, key_file="none", web_port=None, respawn=False,
                     executables=("planner", "coordinator"),
                     node_parameters={"planner": {"generations": generations, "time_limit_s": first_limit,
                                                  "replan_time_limit_s": limit},
                                      "coordinator": {"startup_timeout_s": 3600.0}})
    scenario = fleet_scenario(args)
    return {e.executable: command(e, LIB)
            for e in fleet_nodes(args, scenario, fleet_scenario_file(args, scenario, Path(state_dir)))}


class Fleet(Node):
    """Publishes every UAV's status as its proxy would and notes when each plan arrives."""

    def __init__(self, scenario) -> None:
        super().__init__("replan_latency")
        self.uavs = scenario.uavs
        self.failed: set[str] = set()
        self.plan_id = -1
        self.arrivals: dict[int, float] = {}  # plan id -> monotonic time of arrival
        self.pubs = {u.id: self.create_publisher(UavStatus, itf.uav_topic(u.id, "status"), itf.STREAM)
                     for u in self.uavs}
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.on_plan, itf.LATCHED)
        self.create_timer(0.1, self.publish_all)
        self.lock = threading.Lock()

    def on_plan(self, msg: FleetPlan) -> None:
        with self.lock:
            self.arrivals.setdefault(msg.plan_id, time.monotonic())
            self.plan_id = max(self.plan_id, msg.plan_id)

    def status(self, uav, state: int) -> UavStatus:
        msg = UavStatus(uav_id=uav.id, plan_id=max(self.plan_id, 0), state=state, battery_s=uav.endurance_s,
                        battery_pct=100.0, current_waypoint=0, detail="failed by the bench" if
                        state == UavStatus.FAILED else "")
        msg.header = itf.header(self.get_clock().now().to_msg())
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = uav.start_x, uav.start_y, 50.0
        return msg

    def publish_all(self) -> None:
        if self.plan_id < 0:
            return
        for uav in self.uavs:
            self.pubs[uav.id].publish(self.status(uav, UavStatus.FAILED if uav.id in self.failed else
                                                  UavStatus.EN_ROUTE))

    def fail(self, uav_id: str) -> float:
        """Publish ``uav_id``'s first FAILED status now; the monotonic time of it."""
        uav = next(u for u in self.uavs if u.id == uav_id)
        self.failed.add(uav_id)
        t = time.monotonic()
        self.pubs[uav_id].publish(self.status(uav, UavStatus.FAILED))
        return t


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sensors", type=int, default=1000)
    parser.add_argument("--uavs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="scenario and planner seed")
    parser.add_argument("--failures", type=int, default=8, help="UAVs failed one after the other")
    parser.add_argument("--limit", type=float, default=0.5, help="the planner's replan_time_limit_s")
    parser.add_argument("--generations", type=int, default=20, help="of the first plan")
    parser.add_argument("--first-limit", type=float, default=0.0,
                        help="the planner's time_limit_s: wall-clock cap of the first plan (0 = none: it ends on "
                             "--generations)")
    parser.add_argument("--settle", type=float, default=3.0, help="wall s between a new plan and the next failure")
    args = parser.parse_args()
    if not 1 <= args.failures < args.uavs:
        parser.error(f"--failures: must be in [1, {args.uavs - 1}] (--uavs {args.uavs})")
    scenario = large_scenario(args.sensors, args.uavs, args.seed)
    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="replan_latency_") as tmp:
        path = Path(tmp) / "scenario.yaml"
        save_scenario(scenario, path)
        commands = fleet_commands(path, tmp, args.seed, args.generations, args.first_limit, args.limit)
        planner_log = open(Path(tmp) / "planner.log", "w+")
        procs = [
            subprocess.Popen(commands["planner"], stdout=planner_log, stderr=subprocess.STDOUT, text=True),
            subprocess.Popen(commands["coordinator"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
        rclpy.init()
        fleet = Fleet(scenario)
        executor = SingleThreadedExecutor()
        executor.add_node(fleet)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        rows = []
        try:
            started = time.monotonic()
            cap = f", at most {args.first_limit:g} s" if args.first_limit else ""
            print(f"{scenario.name}: waiting for plan 0 ({args.generations} generations{cap})", flush=True)
            while fleet.plan_id < 0:
                if any(p.poll() is not None for p in procs):
                    raise SystemExit("replan_latency: a node exited before plan 0; planner log:\n"
                                     + (Path(tmp) / "planner.log").read_text()[-2000:])
                time.sleep(0.1)
            print(f"plan 0 after {time.monotonic() - started:.1f} s; failing {args.failures} UAVs, "
                  f"replan_time_limit_s {args.limit:g}", flush=True)
            time.sleep(args.settle)
            for k in range(args.failures):
                uav_id = scenario.uavs[k].id
                expected = fleet.plan_id + 1
                t0 = fleet.fail(uav_id)
                deadline = t0 + 60.0
                while expected not in fleet.arrivals and time.monotonic() < deadline:
                    time.sleep(0.005)
                if expected not in fleet.arrivals:
                    raise SystemExit(f"replan_latency: no plan {expected} within 60 s of {uav_id}'s failure")
                latency = fleet.arrivals[expected] - t0
                time.sleep(args.settle)
                planner_log.flush()
                served = {int(m[1]): m for m in SERVED.finditer((Path(tmp) / "planner.log").read_text())}
                m = served.get(expected)
                rows.append((uav_id, expected, latency, *((float(x) for x in m.groups()[1:]) if m else ())))
                print(f"  {uav_id} failed -> plan {expected} on fleet/plan after {latency:.3f} s"
                      + (f" (planner: checks {m[3]} s, re-plan {m[4]} s, store and fleet/plan {m[5]} s; then "
                         f"routes, network, markers {m[6]} s)" if m else ""), flush=True)
        finally:
            for p in procs:
                p.send_signal(2)
            for p in procs:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
            executor.shutdown()
            spinner.join(timeout=5.0)
            fleet.destroy_node()
            rclpy.try_shutdown()
    latencies = [r[2] for r in rows]
    print(f"\n{scenario.name}, {len(rows)} failures, replan_time_limit_s {args.limit:g}: failure -> new plan "
          f"median {statistics.median(latencies):.3f} s, max {max(latencies):.3f} s (budget {args.limit + 0.3:g} s); "
          f"load {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    full = [r for r in rows if len(r) == 8]
    if full:
        print("medians: planner request checks {:.3f} s, re-plan {:.3f} s, store and fleet/plan {:.3f} s; the rest "
              "(coordinator: status to request; DDS; this subscriber) {:.3f} s; after fleet/plan the planner "
              "publishes routes, network, markers in {:.3f} s".format(
                  *(statistics.median(r[i] for r in full) for i in (4, 5, 6)),
                  statistics.median(r[2] - r[4] - r[5] - r[6] for r in full),
                  statistics.median(r[7] for r in full)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
