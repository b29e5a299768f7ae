"""Helper of test_lossy_link: two sim proxies and a coordinator behind a lossy loopback.

Run it only inside a network namespace of its own (``unshare -n``, lo up): it drops ``--loss``
of the packets on ``lo`` with ``iptables -m statistic`` and holds DDS to UDPv4 (shared memory
would carry the data past the loss). The proxies are separate processes (the installed
executable), started with the coordinator, which runs here (``status_timeout_s`` 1.5,
``startup_timeout_s`` 3) and gets no plan. Phases: until both UAVs are heard; ``--seconds`` of
loss; uav_1's proxy stopped (SIGSTOP) for 1 s; uav_2's proxy killed -9. Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(Path(__file__).parent / "fixtures" / "proxy_scenario.yaml")
UAVS = ("uav_1", "uav_2")
TIMEOUT_S, STARTUP_S, FREEZE_S = 1.5, 3.0, 1.0


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--loss", type=float, required=True)
    parser.add_argument("--seconds", type=float, required=True)
    args = parser.parse_args()
    if [line.split(":")[0].strip() for line in Path("/proc/self/net/dev").read_text().splitlines()[2:]] != ["lo"]:
        print("lossy_link: not in a loopback-only network namespace", file=sys.stderr)
        return 2
    subprocess.run(["iptables", "-A", "INPUT", "-i", "lo", "-m", "statistic", "--mode", "random",
                    "--probability", str(args.loss), "-j", "DROP"], check=True)
    os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    os.environ["UAV_FLEET_STATE_DIR"] = tempfile.mkdtemp(prefix="lossy_link_")  # a mission of its own
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from uav_fleet_planner.nodes.coordinator import CoordinatorNode

    lib = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
    procs = {u: subprocess.Popen([str(lib / "uav_proxy"), "--ros-args", "-r", f"__ns:=/{u}", "-p", f"uav_id:={u}",
                                  "-p", f"scenario_file:={SCENARIO}", "-p", "status_rate_hz:=10.0"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for u in UAVS}
    rclpy.init()
    coordinator = CoordinatorNode(parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("status_timeout_s", value=TIMEOUT_S),
        Parameter("startup_timeout_s", value=STARTUP_S)])
    executor = SingleThreadedExecutor()
    executor.add_node(coordinator)
    t0 = time.monotonic()
    first: dict[str, float] = {}  # uav -> wall s after start of its first status
    levels: dict[str, set[int]] = {u: set() for u in UAVS}  # link levels seen while sampling
    gaps: dict[str, float] = {u: 0.0 for u in UAVS}  # longest status gap seen while sampling

    def spin(seconds: float, until=lambda: False, sample: bool = False) -> bool:
        levels.update({u: set() for u in UAVS} if sample else {})
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            for u in UAVS:
                if u in coordinator.latest:
                    first.setdefault(u, time.monotonic() - t0)
                if sample:
                    levels[u].add(ord(coordinator.diagnostics.level(link=u) or b"\0"))
                    gaps[u] = max(gaps[u], coordinator.links.quality(u, time.monotonic())[1])
            if until():
                return True
        return False

    result: dict[str, object] = {}
    try:
        result["all_heard"] = spin(60.0, lambda: len(first) == len(UAVS))
        result["first_heard_s"] = first
        spin(args.seconds, sample=True)
        result["dropped_under_loss"] = dict(coordinator.dropped)
        result["levels_under_loss"], result["longest_gap_s"] = {u: sorted(v) for u, v in levels.items()}, dict(gaps)
        procs["uav_1"].send_signal(signal.SIGSTOP)
        spin(FREEZE_S)
        procs["uav_1"].send_signal(signal.SIGCONT)
        spin(0.5, sample=True)
        result["levels_after_freeze"] = sorted(levels["uav_1"])
        result["dropped_after_freeze"] = dict(coordinator.dropped)
        procs["uav_2"].kill()
        killed = time.monotonic()
        gone = spin(10.0, lambda: "uav_2" in coordinator.dropped)
        result["drop_after_kill_s"] = time.monotonic() - killed if gone else None
        result["reason"] = coordinator.dropped.get("uav_2", "")
    finally:
        for p in procs.values():
            p.send_signal(signal.SIGCONT)
            p.kill()
            p.wait()
        coordinator.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
