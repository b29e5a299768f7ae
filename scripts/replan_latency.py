"""Print the node graph's re-plan latency at scale: a UAV reports FAILED -> the new plan on fleet/plan.

Starts the installed planner and coordinator of the fleet description as separate processes on
the bench's scale scenario (``bench.scale.large_scenario``: ``--sensors`` sensors, ``--uavs``
UAVs, saved as YAML) on wall time, with the planner's default ``replan_time_limit_s`` (or ``--limit``). This process stands in for
the uav_proxy processes (one proxy process per UAV is too heavy for this 2-core machine): one
node publishes every UAV's status on its ``<uav>/status`` topic at 10 Hz, as a sim proxy does
(EN_ROUTE at its start, full battery, the plan it was last sent, waypoint 0). Once plan 0 is
out it fails one UAV at a time (its status turns FAILED) and takes the wall time from the
publication of that first FAILED status to the arrival of the next plan on ``fleet/plan``, then
lets the graph settle before the next failure. The coordinator's ``planner_timeout_s`` is 60 s,
so that its fallback re-plan (when the planner seems silent, e.g. just after a long first plan)
does not stand in for the planner's. Prints the two nodes' CPU use while every UAV flies, each
failure with when the coordinator logged the drop and the planner's own breakdown (request
checks, re-plan, publish, from its log), the median and max, and the load. ``--first-limit``
caps the first plan (the planner's ``time_limit_s``), which at thousands of sensors otherwise
runs its ``--generations`` untimed.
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
from typing import NamedTuple

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from uav_fleet_msgs.msg import FleetPlan, UavStatus
from uav_fleet_planner.bench.scale import large_scenario
from uav_fleet_planner.core.scenario import save_scenario
from uav_fleet_planner.fleet.description import FleetArgs, fleet_nodes, fleet_scenario, fleet_scenario_file
from uav_fleet_planner.fleet.runner import command
from uav_fleet_planner.nodes import interfaces as itf
from uav_fleet_planner.nodes.plan_io import PER_UAV_PUB_EVENTS

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SERVED = re.compile(r"re-plan (\d+) served in ([\d.]+) s: request checks ([\d.]+) s, re-plan ([\d.]+) s, "
                    r"store and fleet/plan ([\d.]+) s, routes, network, markers ([\d.]+) s; the plan's note: "
                    r"(?:.*?of the [\d.]+ s limit: )?([^\n]*)")


def fleet_commands(scenario_file: Path, state_dir: str, seed: int, generations: int, limit: float,
                   first_limit: float = 0.0) -> dict[str, list[str]]:
    """The command of the fleet description's planner and coordinator (no proxies, no sim_clock:
    wall time), by executable."""
    args = FleetArgs(scenario_file=str(scenario_file), seed=seed, mission_id="replan_latency", new_mission=True,
                     state_dir=state_dir, key_file="none", web_port=None, respawn=False,
                     executables=("planner", "coordinator"),
                     node_parameters={"planner": {"generations": generations, "time_limit_s": first_limit,
                                                  "replan_time_limit_s": limit},
                                      "coordinator": {"startup_timeout_s": 3600.0, "planner_timeout_s": 60.0}})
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
        self.pubs = {u.id: self.create_publisher(UavStatus, itf.uav_topic(u.id, "status"), itf.STREAM,
                                                 event_callbacks=PER_UAV_PUB_EVENTS)  # as light as 50 proxies' own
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


#: The latency the issue asks of a re-plan at 50 UAVs / 5,000 sensors: failure to new plan (s).
TARGET_S = 1.0


class Failure(NamedTuple):
    """One failure: the wall time to the next plan on fleet/plan, when the coordinator logged the
    drop (s after the FAILED status; None if not found), the planner's logged stages of the
    plan (checks, re-plan, store and fleet/plan, the rest of the topics; empty: not its plan), the
    re-plan's own stages (its note) and the CPU seconds the planner and the coordinator used from
    the failure to the plan's arrival."""

    uav_id: str
    plan_id: int
    latency: float
    seen: float | None
    served: tuple[float, ...]
    stages: str
    cpu: tuple[float, float]


def failure(fleet: Fleet, uav_id: str, logs: dict[str, Path], pids: list[int], settle: float) -> Failure:
    """Fail ``uav_id``, wait for the next plan and for the planner's log of it (at most ``settle``
    s past the plan), then let the graph settle for ``settle`` s; ``pids``: the planner's and
    the coordinator's processes."""
    expected = fleet.plan_id + 1
    cpu_before = [cpu_s(p) for p in pids]
    wall, t0 = time.time(), fleet.fail(uav_id)
    while expected not in fleet.arrivals and time.monotonic() < t0 + 60.0:
        time.sleep(0.005)
    cpu = tuple(cpu_s(p) - b for p, b in zip(pids, cpu_before))
    if expected not in fleet.arrivals:
        raise SystemExit(f"replan_latency: no plan {expected} within 60 s of {uav_id}'s failure")
    latency = fleet.arrivals[expected] - t0
    served = None
    for _ in range(int(settle / 0.05)):
        served = next((m for m in SERVED.finditer(logs["planner"].read_text()) if int(m[1]) == expected), None)
        if served:
            break
        time.sleep(0.05)
    dropped = re.search(rf"\[(\d+\.\d+)\] \[coordinator\]: {re.escape(uav_id)} dropped out",
                        logs["coordinator"].read_text())
    time.sleep(settle)
    return Failure(uav_id, expected, latency, float(dropped[1]) - wall if dropped else None,
                   tuple(float(x) for x in served.groups()[2:6]) if served else (), served[7] if served else "", cpu)


def row_text(r: Failure) -> str:
    """One failure, as printed."""
    seen = f"; the coordinator saw it after {r.seen:.3f} s" if r.seen is not None else ""
    made = (f" (planner: checks {r.served[0]:.3f} s, re-plan {r.served[1]:.3f} s, store and fleet/plan "
            f"{r.served[2]:.3f} s; then routes, network, markers {r.served[3]:.3f} s)" if r.served
            else " (not the planner's plan: the coordinator's fallback?)")
    return (f"{r.uav_id} failed -> plan {r.plan_id} on fleet/plan after {r.latency:.3f} s{seen}{made}; CPU until "
            f"then: planner {r.cpu[0]:.2f} s, coordinator {r.cpu[1]:.2f} s" + (f"\n    re-plan stages: {r.stages}"
                                                                               if r.stages else ""))


def cpu_s(pid: int) -> float:
    """CPU seconds (user + system) process ``pid`` has used so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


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
        commands = fleet_commands(path, tmp, args.seed, args.generations, args.limit, args.first_limit)
        logs = {name: Path(tmp) / f"{name}.log" for name in ("planner", "coordinator")}
        procs = [subprocess.Popen(commands[name], stdout=open(log, "w"), stderr=subprocess.STDOUT)
                 for name, log in logs.items()]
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
                                     + logs["planner"].read_text()[-2000:])
                time.sleep(0.1)
            print(f"plan 0 after {time.monotonic() - started:.1f} s; failing {args.failures} UAVs, "
                  f"replan_time_limit_s {args.limit:g}", flush=True)
            before, t_before = [cpu_s(p.pid) for p in procs], time.monotonic()
            time.sleep(args.settle)
            busy = [(cpu_s(p.pid) - b) / (time.monotonic() - t_before) for p, b in zip(procs, before)]
            print("while every UAV flies (statuses at 10 Hz): " + ", ".join(
                f"{n} {b:.0%} of a core" for n, b in zip(logs, busy)), flush=True)
            for k in range(args.failures):
                rows.append(failure(fleet, scenario.uavs[k].id, logs, [p.pid for p in procs], args.settle))
                print("  " + row_text(rows[-1]), flush=True)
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
    latencies = [r.latency for r in rows]
    print(f"\n{scenario.name}, {len(rows)} failures, replan_time_limit_s {args.limit:g}: failure -> new plan "
          f"median {statistics.median(latencies):.3f} s, max {max(latencies):.3f} s (target {TARGET_S:g} s); "
          f"load {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    full = [r for r in rows if r.served and r.seen is not None]
    if full:
        med = {name: statistics.median(f(r) for r in full) for name, f in (
            ("seen", lambda r: r.seen), ("checks", lambda r: r.served[0]), ("replan", lambda r: r.served[1]),
            ("store", lambda r: r.served[2]), ("after", lambda r: r.served[3]),
            ("rest", lambda r: r.latency - r.seen - sum(r.served[:3])))}
        print(f"medians: the coordinator saw the failure after {med['seen']:.3f} s; the planner's request checks "
              f"{med['checks']:.3f} s, re-plan {med['replan']:.3f} s, store and fleet/plan {med['store']:.3f} s; the "
              f"rest (coordinator: drop to request; DDS; this subscriber) {med['rest']:.3f} s; after fleet/plan the "
              f"planner publishes routes, network, markers in {med['after']:.3f} s")
    print("CPU from failure to plan, medians: planner "
          f"{statistics.median(r.cpu[0] for r in rows):.2f} s, coordinator {statistics.median(r.cpu[1] for r in rows):.2f} s")
    fallback = [r.plan_id for r in rows if not r.served]
    if fallback:
        print(f"plans {fallback}: not made by the planner (the coordinator's fallback, or the planner's log is late)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
