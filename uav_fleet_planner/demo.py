"""``make demo``: the whole graph on one DDS domain, one process, simulated time.

Starts sim_clock, the planner, one sim uav_proxy per UAV and the coordinator on one executor,
lets one UAV fail mid-mission, waits until the coordinator declares the mission finished, and
prints Table 1 as planned and as flown; figures go to ``--out-dir``. :func:`run_mission` is the
same runner the mission tests use.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

try:  # the ROS 2 environment: without it, one line saying what to source instead of a traceback
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from uav_fleet_msgs.msg import FleetPlan, MissionProgress, UavStatus
except ImportError as e:
    if __name__ != "__main__":
        raise
    print(f"make demo: error: the ROS 2 environment is not sourced ({e}): run 'source install/setup.bash' "
          "after 'make setup' (or 'colcon build'), or run 'make demo'", file=sys.stderr)
    raise SystemExit(2) from None

from .core.mission.flight_log import FlightLog, flown_metrics
from .core.metrics import Metrics, table1
from .core.plan import Plan
from .core.scenario import Scenario
from .core.search.settings import Mode
from .fleet.description import FleetArgs, fleet_nodes, fleet_scenario
from .nodes import interfaces as itf
from .nodes.coordinator import CoordinatorNode
from .nodes.planner import PlannerNode
from .nodes.recorder import RecorderNode
from .nodes.sim_clock import SimClockNode
from .nodes.uav_proxy import UavProxyNode
from .nodes.web_view import WebViewNode
from .web.server import WebViewError


class MissionRecorder(Node):
    """Listens to plans, statuses and progress; keeps the flight log and re-plan latencies."""

    def __init__(self, uav_ids: list[str], **kwargs) -> None:
        super().__init__("mission_recorder", **kwargs)
        self.plans: list[FleetPlan] = []
        self.progress: MissionProgress | None = None
        self.latest: dict[str, UavStatus] = {}
        self.log = FlightLog()
        self.first_failure_wall: float | None = None
        self.replan_latency_s: list[float] = []
        self.create_subscription(FleetPlan, itf.FLEET_PLAN, self.on_plan, itf.PLANS_IN)
        self.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self.on_progress, itf.LATCHED)
        for uav_id in uav_ids:
            self.create_subscription(UavStatus, itf.uav_topic(uav_id, "status"), self.on_status, itf.STREAM)

    def on_plan(self, msg: FleetPlan) -> None:
        self.plans.append(msg)
        if self.first_failure_wall is not None and msg.plan_id > 0:
            self.replan_latency_s.append(time.monotonic() - self.first_failure_wall)
            self.first_failure_wall = None

    def on_progress(self, msg: MissionProgress) -> None:
        self.progress = msg

    @property
    def finished(self) -> bool:
        """The coordinator has declared the mission finished."""
        return bool(self.progress and self.progress.finished)

    def result(self, planner: PlannerNode, wall_s: float) -> "MissionResult":
        """What the mission produced so far."""
        return MissionResult(planner.scenario, list(planner.plans), list(self.plans), self.progress,
                             dict(self.latest), self.log, list(self.replan_latency_s), wall_s, self.finished)

    def on_status(self, msg: UavStatus) -> None:
        self.latest[msg.uav_id] = msg
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.log.record(msg.uav_id, t, msg.state, msg.pose.position.x, msg.pose.position.y, msg.battery_s,
                        msg.sensors_collected)
        if msg.state in (UavStatus.FAILED, UavStatus.LOST) and self.first_failure_wall is None and \
                len(self.plans) <= 1:
            self.first_failure_wall = time.monotonic()


@dataclass
class MissionResult:
    """What a mission run produced."""

    scenario: Scenario
    plans: list[Plan]  # every plan the planner made, first one first
    plan_msgs: list[FleetPlan]  # the plans as received on /fleet/plan
    progress: MissionProgress | None
    statuses: dict[str, UavStatus]
    log: FlightLog
    replan_latency_s: list[float]
    wall_s: float
    finished: bool
    flown: Metrics = field(init=False)

    def __post_init__(self) -> None:
        self.flown = flown_metrics(self.log, self.scenario, self.plans[0].mode if self.plans else Mode.COLLABORATIVE)


#: The node class of each executable of the fleet description, for running the graph in one process.
NODE_CLASSES = {"sim_clock": SimClockNode, "planner": PlannerNode, "uav_proxy": UavProxyNode,
                "coordinator": CoordinatorNode, "recorder": RecorderNode, "web_view": WebViewNode}


def mission_nodes(context, scenario_file: str = "", time_scale: float = 200.0,
                  faults: dict[str, dict[str, float]] | None = None, planner_params: dict | None = None,
                  status_rate_hz: float = 20.0, record: str = "", new_mission_id: str = "",
                  coordinator_params: dict | None = None, web_port: int | None = None,
                  key_file: str = "auto") -> list[Node]:
    """The nodes of the fleet description (:func:`.fleet.description.fleet_nodes`: sim_clock, planner,
    one sim uav_proxy per UAV, coordinator, and with ``record`` a bag recorder) on ``context``, then a
    :class:`MissionRecorder` (last); ``faults`` maps a UAV id to fault parameters;
    ``new_mission_id`` set: every node starts that mission afresh; ``planner_params`` and
    ``coordinator_params`` override those nodes' parameters; ``web_port`` set: a web_view too;
    ``key_file``: the fleet key (``auto``: generated for the run, ``none``: unsigned)."""
    args = FleetArgs(scenario_file=scenario_file, time_scale=float(time_scale), record=record,
                     faults={u: {k: float(v) for k, v in f.items()} for u, f in (faults or {}).items()},
                     status_rate_hz=float(status_rate_hz), seed=int((planner_params or {}).get("seed", 0)),
                     mission_id=new_mission_id, new_mission=bool(new_mission_id), web_port=web_port,
                     key_file=key_file)
    scenario = fleet_scenario(args)
    nodes: list[Node] = []
    for e in fleet_nodes(args, scenario, scenario_file):
        extra = {"planner": planner_params, "coordinator": coordinator_params}.get(e.executable)
        params = {**e.parameters, **(extra or {})}
        nodes.append(NODE_CLASSES[e.executable](context=context, namespace=e.namespace or None, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()]))
    nodes.append(MissionRecorder([u.id for u in scenario.uavs], context=context,
                                 parameter_overrides=[Parameter("use_sim_time", value=True)]))
    return nodes


def run_mission(context, scenario_file: str = "", time_scale: float = 200.0,
                faults: dict[str, dict[str, float]] | None = None, planner_params: dict | None = None,
                timeout_s: float = 120.0, record: str = "", new_mission_id: str = "",
                web_port: int | None = None) -> MissionResult:
    """Fly a whole mission on ``context`` (see :func:`mission_nodes`) until it finishes or times out;
    prints the operator page's URL when there is a web_view."""
    nodes = mission_nodes(context, scenario_file, time_scale, faults, planner_params, record=record,
                          new_mission_id=new_mission_id, web_port=web_port)
    for web in (n for n in nodes if isinstance(n, WebViewNode)):
        print(f"operator page at {web.url}", flush=True)
    planner, recorder = next(n for n in nodes if isinstance(n, PlannerNode)), nodes[-1]
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    for n in nodes:
        executor.add_node(n)
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < timeout_s and not recorder.finished:
            executor.spin_once(timeout_sec=0.05)
    finally:
        for n in reversed(nodes):
            executor.remove_node(n)
            n.destroy_node()
        executor.shutdown(timeout_sec=1.0)
    return recorder.result(planner, time.monotonic() - t0)


def converged_at_once(history: list[dict]) -> bool:
    """Within its first 5 % of generations (at least 2) the search made 99 % of its improvement."""
    costs = [float(r["total_cost"]) for r in history]
    if len(costs) < 2:
        return True
    near = next(i for i, c in enumerate(costs) if c - costs[-1] <= 0.01 * (costs[0] - costs[-1]))
    return near <= max(2, len(costs) // 20)


def write_figures(result: MissionResult, out_dir: Path) -> list[Path]:
    """The routes of the first and the final plan, and the convergence of the first plan (with the
    paper's DE on the same settings beside it when the search converged at once), as PNG files."""
    from matplotlib.figure import Figure

    from .core.pipeline import PlannerSettings, plan_mission
    from .core.plotting import SERIES, plot_convergence, plot_routes, series_colours
    from .core.search.settings import SearchSettings

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    planned, final = result.plans[0], result.plans[-1]
    n = len(result.scenario.alive_sensors)
    for plan, name, when in ((planned, "routes_planned.png", "as planned at take-off"),
                             (final, "routes_final_plan.png", "final, after the re-plans" if final.plan_id else
                              "final (no re-plan)")):
        fig = Figure(figsize=(10, 7.5), layout="constrained")
        ax = fig.subplots()
        plot_routes(ax, result.scenario, plan)
        ax.set_title(f"Plan {plan.plan_id}, {when}: {len(plan.visited_sensors)} of {n} sensors on routes\n"
                     f"({plan.mode}, {plan.algorithm})")
        paths.append(out_dir / name)
        fig.savefig(paths[-1], dpi=110)
    search = SearchSettings(**planned.settings["search"])
    runs = [(str(planned.algorithm), planned.history)]
    if converged_at_once(planned.history) and search.algorithm != "paper":
        paper = plan_mission(result.scenario, PlannerSettings(replace(search, algorithm="paper", time_limit=None)))
        runs.append(("paper's DE", paper.history))
    fig = Figure(figsize=(20, 4.6 * len(runs)), layout="constrained")
    for row, (label, history) in zip(fig.subplots(len(runs), len(SERIES), squeeze=False), runs):
        for ax, what in zip(row, SERIES):
            plot_convergence(ax, history, what=what, label=label, uavs=series_colours(result.scenario, planned))
    fig.suptitle(f"Convergence of the first plan: best plan per generation ({planned.generations_run} "
                 f"generations, population {search.population}, seed {search.seed})"
                 + ("\nthe memetic search converged within a few generations, so the paper's DE on the same settings "
                    "is shown below" if len(runs) > 1 else ""))
    paths.append(out_dir / "convergence.png")
    fig.savefig(paths[-1], dpi=110)
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="make demo", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="", help="scenario YAML (default: the built-in one)")
    parser.add_argument("--time-scale", type=float, default=120.0, help="simulated s per wall s")
    parser.add_argument("--fail-uav", default="uav_2", help="UAV that fails mid-mission ('' = none)")
    parser.add_argument("--fail-at", type=float, default=1200.0, help="failure time, s after take-off")
    parser.add_argument("--out-dir", default="out/demo", help="where the figures, tables and the bag go")
    parser.add_argument("--no-record", action="store_true", help="do not record the mission as a rosbag2")
    parser.add_argument("--web-port", type=int, default=8080, help="port of the operator page (0 = any free one)")
    parser.add_argument("--no-web", action="store_true", help="start no web_view (no operator page)")
    args = parser.parse_args(argv)

    out = Path(args.out_dir)
    bag = out / "mission_bag"
    if bag.is_dir() and (bag / "metadata.yaml").is_file():  # the previous demo's recording
        shutil.rmtree(bag)
    out.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    faults = {args.fail_uav: {"fail_at_s": args.fail_at}} if args.fail_uav else {}
    try:
        result = run_mission(rclpy.get_default_context(), args.scenario, args.time_scale, faults,
                             record="" if args.no_record else str(bag), new_mission_id="demo",
                             web_port=None if args.no_web else args.web_port)
    except WebViewError as e:
        print(f"make demo: error: {e} (try --web-port 0, or --no-web)", file=sys.stderr)
        return 2
    finally:
        rclpy.try_shutdown()
    planned = result.plans[0]
    text = table1(planned, result.flown, labels=["as planned (plan 0)", "as flown"])
    (out / "table1.txt").write_text(text + "\n")
    print(text)
    p = result.progress
    print(f"\nmission {'finished' if result.finished else 'NOT finished'} in {result.wall_s:.1f} s wall "
          f"(time scale {args.time_scale:g}); plans: {len(result.plans)}; "
          f"re-plan latency (failure seen -> new plan): {', '.join(f'{x:.3f} s' for x in result.replan_latency_s)}")
    if p is not None:
        print(f"sensors: {p.collected} collected, {p.abandoned} abandoned, {p.pending} pending, "
              f"{p.assigned} assigned of {p.total}; dropped UAVs: {', '.join(p.dropped_uavs) or 'none'}")
    for path in write_figures(result, out):
        print(f"wrote {path}")
    if not args.no_record:
        print(f"wrote {bag} (rosbag2, MCAP; `ros2 bag info {bag}`)")
    return 0 if result.finished else 1


if __name__ == "__main__":
    sys.exit(main())
