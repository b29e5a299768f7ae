"""Run the fault campaign: one mission per fault, the graph as separate processes, one table.

Every row is a new mission (its own ``mission_id``, one state folder for the campaign) of the
built-in scenario (128 sensors, 4 sim UAVs) at ``--time-scale``, its nodes and their parameters
those of the fleet description (:func:`fleet`). The fault is injected
``--inject-after`` wall seconds after the first take-off; the row ends when the coordinator
declares the mission finished (or after ``--row-timeout``). An observer node in this process
listens to ``/fleet/progress``, ``/fleet/plan``, every ``/<uav>/status`` and ``sensor_data``,
``/clock`` and ``/diagnostics``: *collected twice* counts sensors that two UAVs report read,
*recovery* is the wall time from the fault to the graph being whole again (the restarted node
heard, or the re-plan published), *reads not in the ledger* counts (sensor, UAV) reads that the
coordinator's mission store has no upload record of. Every row's graph signs and checks its
mission traffic with a fleet key generated for the campaign (the observer signs its own sensor
updates and re-plan calls as an operator would); the note names what each node refused by
authentication (from its ``/diagnostics``). A forged status or re-plan request, or a replay,
is held when the mission ends as the fault-free row does: nobody dropped for it.

UDP loss uses ``iptables -m statistic`` on ``lo`` and only inside a network namespace that has
nothing but loopback (the one ``scripts/loopback.sh`` makes); DDS is then held to UDPv4
(``FASTDDS_BUILTIN_TRANSPORTS``), since shared memory would bypass the loss. A row that cannot
run here says why.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
import signal
import subprocess
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from uav_fleet_msgs.msg import FleetPlan, MissionProgress, SensorData, SensorNetworkUpdate, SensorNode, UavStatus
from uav_fleet_msgs.srv import Replan

from ..core.auth import FleetKey, KeyRing, Signer, generate_key_file
from ..core.table import markdown
from ..fleet.description import FleetArgs, NodeEntry, Value, fleet_nodes, fleet_scenario, fleet_scenario_file
from ..fleet.runner import PACKAGE, command
from ..mission_store import MissionStore
from ..nodes import interfaces as itf
from ..nodes.auth import PARAMETERS as AUTH_PARAMETERS, MessageAuth, signed
from ..nodes.parameters import declare

TRANSPORTS = "FASTDDS_BUILTIN_TRANSPORTS"
#: DE generations of the first plan: the campaign is about faults, not the last percent of the plan.
GENERATIONS = 20
#: ``detail`` of the campaign's forged statuses (the observer leaves them out of its counts).
FORGED = "forged"
AIRBORNE = (UavStatus.TAKING_OFF, UavStatus.EN_ROUTE, UavStatus.COLLECTING, UavStatus.RETURNING)


def bin_dir() -> Path:
    """The folder of the installed node executables (``lib/uav_fleet_planner`` on AMENT_PREFIX_PATH)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        path = Path(prefix) / "lib" / PACKAGE
        if (path / "planner").is_file():
            return path
    found = shutil.which("planner")
    if found is None:
        raise FileNotFoundError("executable 'planner' not found: run make setup and source scripts/env.sh")
    return Path(found).parent


def fleet(mission_id: str, state_dir: str, time_scale: float, key_file: str, faults: dict[str, dict[str, float]],
          node_parameters: dict[str, dict[str, Value]]) -> list[NodeEntry]:
    """One row's graph, from the fleet description: the built-in scenario's sim fleet (sim_clock,
    planner, one uav_proxy per UAV, coordinator) on mission ``mission_id``, without recorder and web
    view, not respawned (the campaign kills and restarts the nodes itself)."""
    args = FleetArgs(time_scale=time_scale, faults=faults, mission_id=mission_id, state_dir=state_dir,
                     key_file=key_file or "none", web_port=None, respawn=False, node_parameters=node_parameters)
    scenario = fleet_scenario(args)
    return fleet_nodes(args, scenario, fleet_scenario_file(args, scenario, Path(state_dir)))


def node_kind(entry: NodeEntry) -> str:
    """How the campaign names a node: its executable, or for a uav_proxy its UAV's id."""
    return str(entry.parameters["uav_id"]) if entry.executable == "uav_proxy" else entry.executable


def loopback_only() -> bool:
    """This process's network namespace has no interface but ``lo``."""
    lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    return [line.split(":")[0].strip() for line in lines] == ["lo"]


class Observer(Node):
    """What the campaign sees of the graph: progress, plans, statuses, uploads, clock, diagnostics."""

    def __init__(self, uav_ids: tuple[str, ...], key_file: str = "", **kwargs) -> None:
        super().__init__("fault_observer", parameter_overrides=[Parameter("key_file", value=key_file)], **kwargs)
        declare(self, AUTH_PARAMETERS)
        self.auth = MessageAuth(self)  # the operator: signs its sensor updates and re-plan calls
        self.genuine: dict[str, UavStatus] = {}  # uav id -> its latest status as received (signed)
        self.auth_refused: dict[str, dict[str, str]] = {}  # node -> refused_<kind> -> count, from /diagnostics
        self.progress: MissionProgress | None = None
        self.progress_wall = 0.0
        self.plans: list[tuple[float, int]] = []  # (wall, plan id)
        self.read_by: dict[int, set[str]] = {}
        self.clock_s = -1.0
        self.events: dict[str, list[float]] = {}  # "progress", "clock", "diag:<name>", "status:<uav>" -> walls
        self.takeoff_wall: float | None = None
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.on_progress, itf.LATCHED)
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.on_plan, itf.PLANS_IN)
        self.create_subscription(Clock, "/clock", self.on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)
        for uav_id in uav_ids:
            self.create_subscription(UavStatus, itf.uav_topic(uav_id, "status"),
                                     lambda m, u=uav_id: self.on_status(u, m), itf.STREAM)
            self.create_subscription(SensorData, itf.uav_topic(uav_id, "sensor_data"),
                                     lambda m, u=uav_id: self.on_data(u, m), itf.STREAM)
        self.updates = self.create_publisher(SensorNetworkUpdate, itf.FLEET_SENSOR_UPDATES, 10)
        self.status_pub = self.create_publisher(UavStatus, itf.uav_topic("uav_1", "status"), itf.STREAM)
        self.uav_2_status = self.create_publisher(UavStatus, itf.uav_topic("uav_2", "status"), itf.STREAM)
        self.replan = self.create_client(Replan, itf.REPLAN_SERVICE)

    def note(self, event: str) -> None:
        self.events.setdefault(event, []).append(time.monotonic())

    def first(self, event: str, after: float) -> float | None:
        """Wall time of the first ``event`` after ``after`` (None: not yet)."""
        return next((w for w in self.events.get(event, []) if w > after), None)

    def on_progress(self, msg: MissionProgress) -> None:
        self.progress, self.progress_wall = msg, time.monotonic()
        self.note("progress")

    def on_plan(self, msg: FleetPlan) -> None:
        self.plans.append((time.monotonic(), msg.plan_id))

    def on_clock(self, msg: Clock) -> None:
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        if t != self.clock_s:
            self.clock_s = t
            self.note("clock")

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.note(f"diag:{s.name}")
            if s.name.endswith(": authentication"):
                self.auth_refused[s.name.rsplit(":", 1)[0]] = {v.key: v.value for v in s.values
                                                              if v.key.startswith("refused_")}

    def on_status(self, topic_uav: str, msg: UavStatus) -> None:
        if msg.uav_id != topic_uav or msg.detail == FORGED:
            return  # the campaign's own poisoned statuses
        self.genuine[topic_uav] = msg
        self.note(f"status:{topic_uav}")
        for sid in msg.sensors_collected:
            self.read_by.setdefault(int(sid), set()).add(topic_uav)
        if msg.state in AIRBORNE and self.takeoff_wall is None:
            self.takeoff_wall = time.monotonic()

    def on_data(self, topic_uav: str, msg: SensorData) -> None:
        if msg.ok and msg.uav_id == topic_uav:
            self.read_by.setdefault(int(msg.sensor_id), set()).add(topic_uav)

    def last_plan_id(self) -> int:
        return max((p for _, p in self.plans), default=-1)


class Graph:
    """The graph's processes for one mission: start, kill -9, freeze, resume, restart each node."""

    def __init__(self, mission_id: str, entries: list[NodeEntry], bin_dir: Path, env: dict[str, str],
                 log_dir: Path) -> None:
        self.mission_id = mission_id
        self.entries = {node_kind(e): e for e in entries}  # in start order
        self.bin_dir, self.env, self.log_dir = bin_dir, env, log_dir
        self.procs: dict[str, subprocess.Popen] = {}

    @property
    def kinds(self) -> list[str]:
        """Every node, in start order: sim_clock, planner, each UAV's proxy, coordinator."""
        return list(self.entries)

    def command(self, kind: str) -> list[str]:
        return command(self.entries[kind], self.bin_dir)

    def start(self, kind: str) -> None:
        log = open(self.log_dir / f"{self.mission_id}.{kind}.log", "a")
        self.procs[kind] = subprocess.Popen(self.command(kind), stdout=log, stderr=subprocess.STDOUT, env=self.env)
        log.close()

    def signal(self, kind: str, sig: signal.Signals) -> None:
        proc = self.procs[kind]
        if proc.poll() is None:
            proc.send_signal(sig)
            if sig == signal.SIGKILL:
                proc.wait(10)

    def kill(self, kind: str) -> None:
        self.signal(kind, signal.SIGKILL)

    def restart(self, kind: str) -> None:
        self.kill(kind)
        self.start(kind)

    def stop_all(self) -> dict[str, int | None]:
        """SIGCONT then SIGINT every node still running; their exit codes (None: had to be killed)."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGCONT)
                proc.send_signal(signal.SIGINT)
        codes: dict[str, int | None] = {}
        deadline = time.monotonic() + 10
        for kind, proc in self.procs.items():
            try:
                codes[kind] = proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                codes[kind] = None
        return codes


@dataclass
class Row:
    """One fault and how the mission ended."""

    fault: str
    finished: bool = False
    collected: int = 0
    abandoned: Counter = field(default_factory=Counter)
    pending: int = -1
    assigned: int = -1
    twice: int = 0
    unrecorded: int = 0  # (sensor, UAV) reads seen that the coordinator's store has no upload of
    recovery_s: float | None = None
    note: str = ""
    expected_unfinished: bool = False  # the fault leaves nobody to finish the mission
    held: bool | None = None  # a forgery or replay: refused by authentication and nobody dropped

    @property
    def bad(self) -> bool:
        """A sensor collected twice, or where the mission should have finished: one pending,
        assigned, ended "mission ended" or read without an upload in the ledger."""
        return self.twice > 0 or self.held is False or (not self.expected_unfinished and (
            self.pending != 0 or self.assigned != 0 or self.unrecorded > 0 or self.abandoned["mission ended"] > 0))


@dataclass(frozen=True)
class Fault:
    """A row of the campaign: what to inject, when the graph counts as recovered, its set-up."""

    name: str
    inject: Callable[[Graph, Observer], str]  # returns a note ("" when none)
    recovered: Callable[[Observer, float, int], float | None] | None = None  # (observer, fault wall, plan at
    # fault) -> wall time the graph was whole again, None while it is not
    faults: dict[str, dict[str, float]] = field(default_factory=dict)  # uav id -> fault parameter -> s
    loss: float = 0.0  # UDP loss probability on lo
    finishes: bool = True  # False: the fault leaves nobody able to finish the mission
    forgery: bool = False  # True: held only when authentication refuses it and nobody is dropped


def _after(seconds: float, then: Callable[[], None], spin: Callable[[float], None]) -> None:
    spin(seconds)
    then()


def _replanned(obs: Observer, t0: float, plan0: int) -> float | None:
    return min((w for w, p in obs.plans if p > plan0 and w >= t0), default=None)


def _again(event: str) -> Callable[[Observer, float, int], float | None]:
    """Recovered when ``event`` is seen after the fault (the restarted node is heard)."""
    return lambda obs, t0, plan0: obs.first(event, t0 + 0.05)


def _add(obs: Observer, sensor_id: int, x: float, y: float) -> None:
    node = SensorNode(id=sensor_id, priority=80.0, buffer_fill=0.5, residual_energy=1.0, alive=True,
                      data_bytes=500_000)
    node.position.x, node.position.y = x, y
    obs.updates.publish(obs.auth.sign(SensorNetworkUpdate(event=SensorNetworkUpdate.ADDED, sensor=node)))


def faults(spin: Callable[[float], None]) -> list[Fault]:
    """Every row of the campaign, in order; ``spin(s)`` keeps the observer running meanwhile."""
    fail_3 = {"uav_3": {"fail_at_s": 1500.0}}

    def kill(kind: str, restart_after: float | None = None):
        def inject(g: Graph, obs: Observer) -> str:
            g.kill(kind)
            if restart_after is not None:
                _after(restart_after, lambda: g.start(kind), spin)
            return ""
        return inject

    def kill_then_coordinator(g: Graph, obs: Observer) -> str:
        g.kill("uav_2")
        _after(2.0, lambda: g.kill("coordinator"), spin)
        _after(0.5, lambda: g.start("coordinator"), spin)
        return ""

    def two_lost(g: Graph, obs: Observer) -> str:
        g.kill("uav_2")
        g.kill("uav_3")
        return ""

    def freeze(g: Graph, obs: Observer) -> str:
        g.signal("uav_2", signal.SIGSTOP)
        _after(5.0, lambda: g.signal("uav_2", signal.SIGCONT), spin)
        return ""

    def whole_graph(g: Graph, obs: Observer) -> str:
        for kind in g.kinds:
            g.kill(kind)
        spin(0.5)
        for kind in g.kinds:
            g.start(kind)
        return ""

    def nan_add(g: Graph, obs: Observer) -> str:
        _add(obs, 5000, float("nan"), 500.0)
        return ""

    def add_after_kill(g: Graph, obs: Observer) -> str:
        g.kill("uav_2")
        spin(0.2)
        _add(obs, 5001, 1700.0, 1700.0)
        return ""

    def wrong_topic(g: Graph, obs: Observer) -> str:
        msg = UavStatus(uav_id="uav_2", state=UavStatus.FAILED, battery_s=100.0, detail=FORGED)
        for _ in range(5):
            obs.status_pub.publish(obs.auth.sign(msg))  # signed: the id check refuses it
            spin(0.05)
        return ""

    def bogus_replan(g: Graph, obs: Observer) -> str:
        if not obs.replan.wait_for_service(timeout_sec=5):
            return "no /planner/replan"
        answers = []
        for _ in range(2):
            answers.append(_call(obs, obs.auth.sign(Replan.Request(collected_sensor_ids=[13, 999_999],
                                                                    reason="bogus")), spin))
        return "re-plans naming unknown sensors " + "/".join(answers)

    def forged_status(g: Graph, obs: Observer) -> str:
        """FAILED on uav_2's own topic, signed with a key the fleet does not hold."""
        forger = Signer(KeyRing((FleetKey(obs.auth.signer.ring.signing.key_id, secrets.token_bytes(32)),)),
                        "/uav_2/uav_proxy")
        for _ in range(5):
            obs.uav_2_status.publish(signed(UavStatus(uav_id="uav_2", state=UavStatus.FAILED, battery_s=100.0,
                                                      detail=FORGED), forger))
            spin(0.05)
        return ""

    def forged_replan(g: Graph, obs: Observer) -> str:
        """A re-plan dropping uav_2, unsigned."""
        if not obs.replan.wait_for_service(timeout_sec=5):
            return "no /planner/replan"
        return "forged re-plan " + _call(obs, Replan.Request(dropped_uav_ids=["uav_2"], reason=FORGED), spin)

    def replay(g: Graph, obs: Observer) -> str:
        """uav_2's genuine statuses of the last second, published again 20 times."""
        kept = obs.genuine.get("uav_2")
        if kept is None:
            return "no status of uav_2 to replay"
        for _ in range(20):
            obs.uav_2_status.publish(kept)
            spin(0.05)
        return ""

    def burst(g: Graph, obs: Observer) -> str:
        for i in range(10_000):
            _add(obs, 10_000 + i, 200.0 + (i % 100) * 30.0, 200.0 + (i // 100) * 30.0)
        return ""

    return [
        Fault("none", lambda g, o: ""),
        Fault("kill -9 planner, then uav_3 fails", kill("planner"), _replanned, faults=fail_3),
        Fault("kill -9 planner + restart, then uav_3 fails", kill("planner", 0.5), _again("diag:/planner"), faults=fail_3),
        Fault("kill -9 coordinator", kill("coordinator"), finishes=False),
        Fault("kill -9 coordinator + restart", kill("coordinator", 0.5), _again("progress")),
        Fault("kill -9 uav_2, 2 s later coordinator + restart", kill_then_coordinator, _replanned),
        Fault("kill -9 uav_2 proxy (one UAV lost)", kill("uav_2"), _replanned),
        Fault("kill -9 uav_2 proxy + restart", kill("uav_2", 0.5), _again("status:uav_2")),
        Fault("two UAVs lost (kill -9 uav_2, uav_3)", two_lost, _replanned),
        Fault("kill -9 sim_clock", kill("sim_clock"), finishes=False),
        Fault("kill -9 sim_clock + restart", kill("sim_clock", 0.5), _again("clock")),
        Fault("kill -9 every node + restart", whole_graph, _again("progress")),
        Fault("uav_2 proxy frozen 5 s (SIGSTOP, SIGCONT)", freeze, _replanned),
        Fault("UDP loss 5 %", lambda g, o: "", loss=0.05),
        Fault("UDP loss 20 %", lambda g, o: "", loss=0.20),
        Fault("UDP loss 40 %", lambda g, o: "", loss=0.40),
        Fault("sensor ADD with x = NaN, then uav_3 fails", nan_add, faults=fail_3),
        Fault("kill -9 uav_2, then one valid ADD", add_after_kill, _replanned),
        Fault("/uav_1/status saying uav_2 FAILED", wrong_topic),
        Fault("re-plan calls naming unknown sensors", bogus_replan),
        Fault("10,000 sensor ADDs in a burst", burst, _replanned),
        Fault("forged FAILED status on /uav_2/status (wrong key)", forged_status, forgery=True),
        Fault("forged re-plan request (unsigned) dropping uav_2", forged_replan, forgery=True),
        Fault("uav_2's genuine status replayed 20 times", replay, forgery=True),
    ]


def _call(obs: Observer, request: Replan.Request, spin: Callable[[float], None]) -> str:
    """Call the re-plan service: "refused", "accepted" or "unanswered"."""
    future = obs.replan.call_async(request)
    deadline = time.monotonic() + 10
    while not future.done() and time.monotonic() < deadline:
        spin(0.05)
    return "unanswered" if not future.done() else "accepted" if future.result().success else "refused"


def _reason_kind(reason: str) -> str:
    """A reason's kind: its text before the first detail (``mission ended while ...`` -> ``mission ended``)."""
    return re.split(r" while |: | \(|; ", reason, maxsplit=1)[0].strip() or "?"


def run_row(fault: Fault, spin_for, obs: Observer, graph: Graph, inject_after: float, row_timeout: float) -> Row:
    """Start the graph, inject ``fault`` after take-off, wait for the end; the row."""
    row = Row(fault.name)
    for kind in graph.kinds:
        graph.start(kind)
    t_start = time.monotonic()
    while obs.takeoff_wall is None and time.monotonic() - t_start < 120:
        spin_for(0.05)
    if obs.takeoff_wall is None:
        row.note = "no take-off within 120 s"
        return row
    spin_for(max(0.0, obs.takeoff_wall + inject_after - time.monotonic()))
    plan0, t_fault = obs.last_plan_id(), time.monotonic()
    row.note = fault.inject(graph, obs)
    deadline = time.monotonic() + (row_timeout if fault.finishes else 10.0)
    while time.monotonic() < deadline:
        spin_for(0.05)
        if row.recovery_s is None and fault.recovered is not None:
            wall = fault.recovered(obs, t_fault, plan0)
            row.recovery_s = None if wall is None else wall - t_fault
        if obs.progress is not None and obs.progress.finished and obs.progress_wall > t_fault:
            break
    p = obs.progress
    row.finished = bool(p and p.finished)
    if p is not None:
        row.collected, row.pending, row.assigned = p.collected, p.pending, p.assigned
        row.abandoned = Counter(_reason_kind(s.reason) for s in p.sensors if s.state == s.ABANDONED)
    twice = {sid: sorted(uavs) for sid, uavs in sorted(obs.read_by.items()) if len(uavs) > 1}
    row.twice = len(twice)
    if twice:
        row.note = (row.note + "; " if row.note else "") + "read twice: " + ", ".join(
            f"{sid} by {' and '.join(u)}" for sid, u in list(twice.items())[:4])
    refused = "; ".join(f"{node} " + ", ".join(f"{k.removeprefix('refused_')} {n}" for k, n in sorted(kinds.items()))
                        for node, kinds in sorted(obs.auth_refused.items()) if kinds)
    if refused:
        row.note = (row.note + "; " if row.note else "") + "refused: " + refused
    if fault.forgery:
        dropped = list(p.dropped_uavs) if p is not None else []
        row.held = bool(refused) and not dropped
        row.note = (row.note + "; " if row.note else "") + ("held" if row.held else "NOT held") + (
            f" (dropped: {', '.join(dropped)})" if dropped else "")
    row.expected_unfinished = not fault.finishes
    if not fault.finishes and not row.finished:
        row.note = (row.note + "; " if row.note else "") + "nobody left to finish it (expected)"
    return row


def run_campaign(time_scale: float, inject_after: float, row_timeout: float, select: str,
                 log_dir: Path) -> list[Row]:
    """Every selected row (``select``: comma-separated substrings of the fault names; empty: all)."""
    executables = bin_dir()
    state_dir = tempfile.mkdtemp(prefix="uav_faults_")
    key_file = os.path.join(state_dir, "fleet.key")  # every row's graph signs and checks its traffic
    generate_key_file(key_file, "faults")
    log_dir.mkdir(parents=True, exist_ok=True)
    rows: list[Row] = []
    spin_holder: dict[str, Callable[[float], None]] = {}
    for i, fault in enumerate(faults(lambda s: spin_holder["spin"](s))):
        if select and not any(part and part in fault.name for part in select.split(",")):
            continue
        if fault.loss and _loss_unavailable():
            rows.append(Row(fault.name, note=f"not run: {_loss_unavailable()}"))
            print(f"{fault.name}: not run ({_loss_unavailable()})", flush=True)
            continue
        saved = os.environ.get(TRANSPORTS)
        if fault.loss:  # shared memory would carry the data past the loss
            os.environ[TRANSPORTS] = "UDPv4"
        env = dict(os.environ)
        mission_id = f"faults-{i:02d}-{os.getpid()}"
        graph = Graph(mission_id, fleet(mission_id, state_dir, time_scale, key_file, fault.faults,
                                        row_parameters(fault, time_scale)), executables, env, log_dir)
        context = Context()
        rclpy.init(context=context)
        executor = SingleThreadedExecutor(context=context)
        obs = Observer(tuple(k for k, e in graph.entries.items() if e.executable == "uav_proxy"), key_file,
                       context=context)
        executor.add_node(obs)

        def spin_for(seconds: float, executor=executor) -> None:
            end = time.monotonic() + seconds
            while True:
                executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))
                if time.monotonic() >= end:
                    return

        spin_holder["spin"] = spin_for
        if fault.loss:
            _iptables("-A", fault.loss)
        try:
            row = run_row(fault, spin_for, obs, graph, inject_after, row_timeout)
        finally:
            if fault.loss:
                _iptables("-D", fault.loss)
            codes = graph.stop_all()
            executor.remove_node(obs)
            obs.destroy_node()
            executor.shutdown(timeout_sec=1.0)
            context.try_shutdown()
            if saved is None:
                os.environ.pop(TRANSPORTS, None)
            else:
                os.environ[TRANSPORTS] = saved
        uploads = MissionStore.open(graph.mission_id, "coordinator", state_dir)
        recorded = {(u.sensor_id, u.uav_id) for u in uploads.uploads()}
        uploads.close()
        row.unrecorded = sum(1 for sid, uavs in obs.read_by.items() for u in uavs if (sid, u) not in recorded)
        crashed = [k for k, c in codes.items() if c not in (0, -signal.SIGKILL, None)]
        if crashed:
            row.note = (row.note + "; " if row.note else "") + "exit codes " + ", ".join(
                f"{k} {codes[k]}" for k in crashed)
        rows.append(row)
        print(f"{row.fault}: {'finished' if row.finished else 'NOT finished'}, {row.collected} collected, "
              f"{row.pending}/{row.assigned} pending/assigned, {row.twice} twice, {row.unrecorded} reads not in "
              "the ledger", flush=True)
    return rows


def row_parameters(fault: Fault, time_scale: float) -> dict[str, dict[str, Value]]:
    """The planner's and coordinator's parameters of every row, beside their defaults."""
    # a re-plan's round trip (~1 s wall) is flown meanwhile: hold that much battery back
    margin = {"replan_margin_s": round(max(60.0, time_scale), 1)}
    # a short start-up timeout ends a row quickly if a UAV never starts; under loss, discovery
    # itself takes longer, so those rows keep the node's default
    startup = {} if fault.loss else {"startup_timeout_s": 6.0}
    return {"coordinator": {"status_timeout_s": 1.5, **startup, **margin},
            "planner": {**margin, "generations": GENERATIONS}}


def _loss_unavailable() -> str:
    if not loopback_only():
        return "not inside a loopback-only network namespace (run through scripts/loopback.sh as root)"
    if shutil.which("iptables") is None:
        return "iptables not installed (apt-get install iptables)"
    return ""


def _iptables(action: str, probability: float) -> None:
    subprocess.run(["iptables", action, "INPUT", "-i", "lo", "-m", "statistic", "--mode", "random",
                    "--probability", f"{probability}", "-j", "DROP"], check=True)


def table(rows: list[Row]) -> str:
    """The campaign's Markdown table."""
    header = ("fault", "mission finished", "collected", "abandoned by reason", "pending/assigned", "collected twice",
              "reads not in the ledger", "recovery (s)", "note")
    return markdown(header, [
        (r.fault, "yes" if r.finished else "no", str(r.collected),
         ", ".join(f"{k} {n}" for k, n in sorted(r.abandoned.items())) or "0",
         f"{r.pending}/{r.assigned}" if r.pending >= 0 else "-", str(r.twice), str(r.unrecorded),
         f"{r.recovery_s:.1f}" if r.recovery_s is not None else "-", r.note) for r in rows])
