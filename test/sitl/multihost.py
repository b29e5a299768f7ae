"""Multi-host harness: a ground station and one companion computer per UAV, as network namespaces.

Run by ``test_multihost.py`` as root inside ``unshare -n -m --propagation private`` (its own
network and mount namespaces; a tmpfs on /run keeps ``ip netns add`` private to it). It makes
netns ``ground`` (bridge ``br0``, 10.77.0.1/24) and one netns per UAV (``veth`` ``r-<uav>``,
10.77.0.11, .12, ... on the same private /24, its peer ``g-<uav>`` on the bridge), so nothing
touches the machine's interfaces. Each companion runs its SITL (instance 0 on its own loopback)
and its ``uav_proxy``; ground runs the planner, the coordinator and a checker. DDS: discovery
range SUBNET with ``ROS_STATIC_PEERS`` set to every host, UDPv4 only (no shared memory, which
would cross the namespaces). The ground<->companion links drop ``--drop`` of the packets each
way (``iptables -m statistic``); a partition is ``ip link set g-<uav> down``.

Script: once both UAVs fly, ``uav_1``'s link is cut for ``--short`` s and ``uav_2``'s for
``--long`` s, then healed; the run ends when the coordinator declares the mission finished. It
writes a JSON report (the checker's status timeline and final progress, partition times,
iptables drop counters) to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXE = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SUBNET = "10.77.0"
GROUND = f"{SUBNET}.1"


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True)


def build_hosts(uavs: list[str], drop: float) -> dict[str, str]:
    """The namespaces, links and loss; returns uav -> its companion's address."""
    sh("mount", "-t", "tmpfs", "tmpfs", "/run")
    sh("ip", "netns", "add", "ground")
    sh("ip", "-n", "ground", "link", "set", "lo", "up")
    sh("ip", "-n", "ground", "link", "add", "br0", "type", "bridge")
    sh("ip", "-n", "ground", "addr", "add", f"{GROUND}/24", "dev", "br0")
    sh("ip", "-n", "ground", "link", "set", "br0", "up")
    sh("ip", "-n", "ground", "route", "add", "224.0.0.0/4", "dev", "br0")
    addresses = {}
    for i, uav in enumerate(uavs):
        addr = f"{SUBNET}.{11 + i}"
        sh("ip", "netns", "add", uav)
        sh("ip", "-n", uav, "link", "set", "lo", "up")
        sh("ip", "link", "add", f"g-{uav}", "type", "veth", "peer", "name", f"r-{uav}")
        sh("ip", "link", "set", f"g-{uav}", "netns", "ground")
        sh("ip", "link", "set", f"r-{uav}", "netns", uav)
        sh("ip", "-n", "ground", "link", "set", f"g-{uav}", "master", "br0")
        sh("ip", "-n", "ground", "link", "set", f"g-{uav}", "up")
        sh("ip", "-n", uav, "addr", "add", f"{addr}/24", "dev", f"r-{uav}")
        sh("ip", "-n", uav, "link", "set", f"r-{uav}", "up")
        sh("ip", "-n", uav, "route", "add", "224.0.0.0/4", "dev", f"r-{uav}")
        if drop > 0:
            for chain, flag in (("INPUT", "-i"), ("OUTPUT", "-o")):
                sh("ip", "netns", "exec", uav, "iptables", "-A", chain, flag, f"r-{uav}", "-m", "statistic",
                   "--mode", "random", "--probability", f"{drop:g}", "-j", "DROP")
        addresses[uav] = addr
    return addresses


def dropped_packets(uav: str) -> int:
    out = subprocess.run(["ip", "netns", "exec", uav, "iptables", "-L", "-v", "-x", "-n"], capture_output=True,
                         text=True, check=True).stdout
    return sum(int(line.split()[0]) for line in out.splitlines() if "statistic" in line)


class Checker:
    """The checker process in ground: reads its JSON lines into a timeline."""

    def __init__(self, env: dict, uavs: list[str], log: Path):
        code = CHECKER.format(uavs=uavs)
        self.proc = subprocess.Popen(["ip", "netns", "exec", "ground", sys.executable, "-c", code], env=env,
                                     stdout=subprocess.PIPE, stderr=open(log, "wb"), text=True)
        self.events: list[dict] = []
        self.progress: dict | None = None
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            ev = json.loads(line)
            ev["wall"] = time.monotonic()
            if ev["kind"] == "progress":
                self.progress = ev
            else:
                self.events.append(ev)

    def stop(self) -> None:
        """SIGINT, then SIGKILL after 10 s: a checker slow to leave DDS under load must not fail the run;
        everything it printed has been read by then."""
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._thread.join(timeout=10)

    def latest(self, uav: str) -> dict | None:
        return next((e for e in reversed(self.events) if e["kind"] == "status" and e["uav"] == uav), None)

    def wait(self, cond, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if cond():
                return True
            time.sleep(0.1)
        return bool(cond())


CHECKER = '''
import json, sys, rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from uav_fleet_msgs.msg import MissionProgress, UavStatus
from uav_fleet_planner.nodes import interfaces as itf
rclpy.init()
n = Node("multihost_checker")
last = {{}}
def out(d):
    print(json.dumps(d), flush=True)
def on_status(m):
    key = (m.state, m.plan_id, m.current_waypoint, tuple(m.sensors_collected))
    if last.get(m.uav_id) != key:
        last[m.uav_id] = key
        out({{"kind": "status", "uav": m.uav_id, "state": m.state, "plan": m.plan_id, "wp": m.current_waypoint,
             "x": m.pose.position.x, "y": m.pose.position.y, "collected": list(m.sensors_collected)}})
def on_progress(m):
    out({{"kind": "progress", "finished": m.finished, "pending": m.pending, "assigned": m.assigned,
         "collected": m.collected, "abandoned": m.abandoned, "total": m.total, "plan": m.plan_id,
         "dropped": list(m.dropped_uavs),
         "rows": [[r.sensor_id, r.state, r.uav_id, r.reason] for r in m.sensors]}})
for u in {uavs}:
    n.create_subscription(UavStatus, itf.uav_topic(u, "status"), on_status, itf.STREAM)
n.create_subscription(MissionProgress, itf.FLEET_PROGRESS, on_progress, itf.LATCHED)
try:
    rclpy.spin(n)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
'''


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--arducopter", required=True)
    p.add_argument("--workdir", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--speedup", type=float, default=3.0)
    p.add_argument("--drop", type=float, default=0.1)
    p.add_argument("--short", type=float, default=3.0)
    p.add_argument("--long", type=float, default=14.0)
    p.add_argument("--status-timeout", type=float, default=8.0)
    a = p.parse_args()
    import yaml

    sys.path.insert(0, str(ROOT))
    from uav_fleet_planner.core.scenario import load_scenario

    config = ROOT / "config" / "fleet_sitl.yaml"
    scenario_file = ROOT / yaml.safe_load(config.read_text())["/**"]["ros__parameters"]["scenario_file"]
    sc = load_scenario(scenario_file)
    uavs = [u.id for u in sc.uavs]
    work = Path(a.workdir)
    addresses = build_hosts(uavs, a.drop)
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
           "ROS_STATIC_PEERS": ";".join([GROUND, *addresses.values()])}
    procs: list[subprocess.Popen] = []

    def start(host: str, cmd: list[str], name: str, cwd: Path = work) -> None:
        cwd.mkdir(parents=True, exist_ok=True)
        procs.append(subprocess.Popen(["ip", "netns", "exec", host, *cmd], env=env, cwd=cwd,
                                      stdout=open(work / f"{name}.log", "wb"), stderr=subprocess.STDOUT))

    # each companion's SITL is instance 0 on its own loopback: every proxy connects to TCP 5760
    # and the coordinator waits --status-timeout (a node's own section in a params file wins over
    # -p, so the harness writes its own copy)
    doc = yaml.safe_load(config.read_text())
    for u in uavs:
        doc[f"/{u}/uav_proxy"]["ros__parameters"]["connection"] = "tcp:127.0.0.1:5760"
    doc["/coordinator"]["ros__parameters"]["status_timeout_s"] = a.status_timeout
    params = work / "fleet_multihost.yaml"
    params.write_text(yaml.safe_dump(doc))
    common = ["--params-file", str(params), "-p", f"scenario_file:={scenario_file}"]
    report: dict = {"addresses": {"ground": GROUND, **addresses}, "partitions": {}}
    checker = Checker(env, uavs, work / "checker.log")
    try:
        for i, u in enumerate(sc.uavs):
            lat, lon = sc.to_geodetic(u.start_x, u.start_y)
            start(u.id, [a.arducopter, "-S", "--model", "+", "--speedup", f"{a.speedup:g}", "-I", "0",
                         "--sysid", str(i + 1), "--home", f"{lat:.7f},{lon:.7f},{sc.origin_alt:g},0",
                         "--defaults", str(Path(a.arducopter).parent / "copter.parm")], f"sitl-{u.id}", work / u.id)
            start(u.id, [str(EXE / "uav_proxy"), "--ros-args", "-r", f"__ns:=/{u.id}", *common,
                         "-p", "state_dir:=" + str(work / "state")],
                  f"proxy-{u.id}")
        start("ground", [str(EXE / "coordinator"), "--ros-args", *common, "-p", "state_dir:=" + str(work / "state")],
              "coordinator")
        start("ground", [str(EXE / "planner"), "--ros-args", *common, "-p", "replan_margin_s:=20.0",
                         "-p", "state_dir:=" + str(work / "state")], "planner")
        flying = lambda u: (s := checker.latest(u)) is not None and s["state"] in (2, 3)  # noqa: E731
        report["both_flying"] = checker.wait(lambda: all(flying(u) for u in uavs), 150)
        if report["both_flying"]:
            t0 = time.monotonic()
            for u in uavs:
                sh("ip", "-n", "ground", "link", "set", f"g-{u}", "down")
            report["partitions"] = {uavs[0]: [t0, None], uavs[1]: [t0, None]}
            while any(end is None for _, end in report["partitions"].values()):
                for u, length in zip(uavs, (a.short, a.long)):
                    if report["partitions"][u][1] is None and time.monotonic() - t0 >= length:
                        sh("ip", "-n", "ground", "link", "set", f"g-{u}", "up")
                        report["partitions"][u][1] = time.monotonic()
                time.sleep(0.05)
            report["finished"] = checker.wait(lambda: bool(checker.progress and checker.progress["finished"]), 180)
            # the coordinator and this checker each receive a status over the lossy link on their
            # own: the coordinator may have heard the LANDED that finished the mission and the
            # checker not yet; proxies go on publishing at 10 Hz, so give it a few seconds
            kept = [u for u in uavs if u not in (checker.progress or {}).get("dropped", [])]
            checker.wait(lambda: all((s := checker.latest(u)) is not None and s["state"] in (5, 6, 7)  # terminal
                                     for u in kept), 10)
        report["dropped_packets"] = {u: dropped_packets(u) for u in uavs}
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        checker.stop()
        report["events"], report["progress"] = checker.events, checker.progress
        Path(a.out).write_text(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
