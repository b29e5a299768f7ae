"""The one description of a fleet's graph, shared by the ``fleet`` runner, the launch files and the demo.

:func:`fleet_nodes` turns :class:`FleetArgs` into :class:`NodeEntry` items (executable, node
name, namespace, parameters). A simulated fleet is sim_clock, planner, coordinator and one sim
``uav_proxy`` per UAV on simulated time; a SITL fleet has no sim_clock and takes its scenario
(unless one is given), the planner's and coordinator's sections and each proxy's MAVLink
parameters from ``config/fleet_sitl.yaml``. With ``record`` set, a ``recorder`` writes
the mission to a rosbag2 (MCAP) folder; with ``web_port`` set (the runner's and launch files'
default, unless ``no_web``), a ``web_view`` serves the operator page. :data:`ARGUMENTS` lists the arguments with their
defaults, for both argparse and ``DeclareLaunchArgument``.

Names are relative: every node's namespace is relative to the namespace the fleet is started
under (a parent launch file's ``PushRosNamespace``), so the whole fleet moves with it. The one
absolute name of a ROS graph, ``/clock``, is remapped to ``<fleet namespace>/clock`` when the
fleet has a namespace, so two simulated fleets on one domain keep their own time.
With ``respawn`` (the default), :data:`SUPERVISED` nodes are restarted ``respawn_delay`` s after
they exit and carry on from their mission state; :func:`fresh_start` makes a new mission's
first start forget the old state once, so that a restart does not forget it again.

Every tool that starts a graph (the fault campaign, the SIGINT loop, the re-plan latency bench)
takes its nodes from here too, with ``state_dir``, a part of the fleet (``executables``) and more
parameters per executable (``node_parameters``), so a new node or parameter reaches every graph.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import yaml

from ..core.auth import generate_key_file
from ..core.default_scenario import load_default_scenario
from ..core.scenario import Scenario, ScenarioError, load_scenario, save_scenario
from ..mission_store import forget

BACKENDS = ("sim", "mavlink")
#: Every executable a fleet may run, in start order.
EXECUTABLES = ("recorder", "sim_clock", "planner", "uav_proxy", "coordinator", "web_view")
#: Fault parameters of a sim uav_proxy that ``--fail`` may set (seconds after take-off).
FAULTS = ("fail_at_s", "battery_fault_at_s", "link_lost_at_s")

#: (name, default, help) of every fleet argument; launch files declare the same names.
ARGUMENTS = (
    ("scenario", "", "scenario YAML; empty = the built-in Mount Dandenong 128"),
    ("uavs", "", "comma-separated UAV ids to fly; empty = every UAV of the scenario"),
    ("count", "0", "fly the first COUNT UAVs of the scenario (0 = all; ignored when uavs is given)"),
    ("time_scale", "120.0", "simulated s per wall s (sim fleet only)"),
    ("fail", "", "failure injection, comma-separated UAV:SECONDS[:KIND] with KIND one of "
                 "fail (default), battery, link; seconds after take-off (sim fleet only)"),
    ("record", "", "write the mission as a rosbag2 (MCAP) to this folder; empty = no recording"),
    ("seed", "0", "planner seed"),
    ("generations", "", "DE generations t_max of the planner's plans; empty = the planner's default"),
    ("namespace", "", "namespace of the whole fleet (e.g. fleetA: /fleetA/fleet/plan, /fleetA/uav_1/status); "
                      "empty = the root"),
    ("mission_id", "fleet", "mission id of every node's saved state"),
    ("resume", "false", "true: carry on the saved state of mission_id; false: start that mission afresh"),
    ("web_port", "8080", "port of the web_view operator page, http://127.0.0.1:PORT/ (0 = any free port)"),
    ("no_web", "false", "true: start no web_view"),
    ("key_file", "auto", "fleet key file given to every node (mission traffic signed and checked); auto = a fresh "
                         "key generated for this run; none = unsigned"),
    ("respawn", "true", "true: restart sim_clock, planner, coordinator, recorder and web_view when they exit "
                        "(they carry on from their mission state); false: a node that exits stays down"),
    ("respawn_delay", "2.0", "wall seconds from a supervised node's exit to its restart"),
)
#: The nodes a supervised fleet restarts (a uav_proxy that dies is a lost UAV, re-planned around).
SUPERVISED = ("recorder", "sim_clock", "planner", "coordinator", "web_view")
_FAULT_KINDS = {"fail": "fail_at_s", "battery": "battery_fault_at_s", "link": "link_lost_at_s"}


Value = bool | int | float | str


class FleetError(ValueError):
    """An unusable fleet argument; the message names the argument."""


@dataclass(frozen=True)
class NodeEntry:
    """One node of the fleet: ``executable`` of uav_fleet_planner run as ``name`` in ``namespace``."""

    executable: str
    name: str
    namespace: str  # relative to the fleet's base namespace (the root, or a pushed one); "" = that one
    parameters: dict[str, Value] = field(default_factory=dict)
    remappings: tuple[tuple[str, str], ...] = ()  # (from, to) name remappings
    respawn: bool = False  # restarted after ``respawn_delay_s`` when it exits
    respawn_delay_s: float = 0.0

    def full_name(self, base_namespace: str = "") -> str:
        """The node's fully qualified name under ``base_namespace``, e.g. ``/fleetA/planner``."""
        return "/" + "/".join(p for p in (base_namespace.strip("/"), self.namespace, self.name) if p)


@dataclass(frozen=True)
class FleetArgs:
    """What fleet to start; see :data:`ARGUMENTS`."""

    scenario_file: str = ""
    uav_ids: tuple[str, ...] = ()  # () = every UAV of the scenario (or the first ``count``)
    count: int = 0
    time_scale: float = 120.0
    faults: dict[str, dict[str, float]] = field(default_factory=dict)  # uav id -> {fault parameter: s}
    record: str = ""
    seed: int = 0
    generations: int | None = None  # the planner's ``generations``; None = its default
    backend: str = "sim"
    sitl_config: str = ""  # mavlink: params file with each proxy's /<uav>/uav_proxy section
    status_rate_hz: float = 10.0
    namespace: str = ""  # "" = the root; the proxies run in <namespace>/<uav id>
    mission_id: str = ""  # "" = the nodes' default mission id
    new_mission: bool = False  # every node forgets its earlier state of mission_id
    web_port: int | None = None  # a web_view on this port (0 = any free one); None = no web_view
    key_file: str = "auto"  # the nodes' fleet key file; "auto" = generated for the run, "none" = unsigned
    respawn: bool = True  # the SUPERVISED nodes are restarted when they exit
    respawn_delay_s: float = 2.0
    state_dir: str = ""  # the nodes' folder of mission state; "" = their default
    executables: tuple[str, ...] = ()  # () = the whole fleet, else only these (of EXECUTABLES); a sim
    # fleet without its sim_clock runs on wall time
    node_parameters: dict[str, dict[str, Value]] = field(default_factory=dict)  # executable -> more
    # parameters of each of its nodes, given last

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise FleetError(f"backend: {self.backend!r} is not one of {', '.join(BACKENDS)}")
        if not (math.isfinite(self.time_scale) and self.time_scale > 0):
            raise FleetError(f"time_scale: must be a number > 0, not {self.time_scale!r}")
        if self.count < 0:
            raise FleetError(f"count: must be >= 0, not {self.count}")
        if self.generations is not None and self.generations < 0:
            raise FleetError(f"generations: must be >= 0, not {self.generations}")
        if self.web_port is not None and not 0 <= self.web_port <= 65535:
            raise FleetError(f"web_port: must be in 0..65535, not {self.web_port}")
        if not (math.isfinite(self.respawn_delay_s) and self.respawn_delay_s >= 0):
            raise FleetError(f"respawn_delay: must be a number >= 0, not {self.respawn_delay_s!r}")
        if self.backend == "mavlink" and self.faults:
            raise FleetError("fail: failure injection is for the sim fleet only (stop a SITL instance instead)")
        for name, given in (("executables", self.executables), ("node_parameters", self.node_parameters)):
            unknown = [e for e in given if e not in EXECUTABLES]
            if unknown:
                raise FleetError(f"{name}: {unknown[0]!r} is not one of {', '.join(EXECUTABLES)}")

    def runs(self, executable: str) -> bool:
        """Whether the fleet runs ``executable`` at all (``recorder`` and ``web_view`` also need
        ``record`` and ``web_port``)."""
        return not self.executables or executable in self.executables

    @classmethod
    def from_strings(cls, values: dict[str, str], **fixed) -> "FleetArgs":
        """The arguments as typed on a command line or given to a launch file (names of :data:`ARGUMENTS`)."""
        v = {name: default for name, default, _ in ARGUMENTS} | values
        return cls(scenario_file=v["scenario"], uav_ids=_ids(v["uavs"]), count=_number(int, "count", v["count"]),
                   time_scale=_number(float, "time_scale", v["time_scale"]), faults=parse_faults(v["fail"]),
                   record=v["record"], seed=_number(int, "seed", v["seed"]),
                   generations=_number(int, "generations", v["generations"]) if v["generations"].strip() else None,
                   namespace=v["namespace"].strip("/"),
                   mission_id=v["mission_id"], new_mission=not _boolean("resume", v["resume"]),
                   web_port=None if _boolean("no_web", v["no_web"]) else _number(int, "web_port", v["web_port"]),
                   key_file=v["key_file"], respawn=_boolean("respawn", v["respawn"]),
                   respawn_delay_s=_number(float, "respawn_delay", v["respawn_delay"]), **fixed)


def _ids(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def _number(kind: type, name: str, text: str):
    try:
        return kind(text)
    except ValueError:
        raise FleetError(f"{name}: not a{'n integer' if kind is int else ' number'}: {text!r}") from None


def _boolean(name: str, text: str) -> bool:
    if text.lower() not in ("true", "false"):
        raise FleetError(f"{name}: not true or false: {text!r}")
    return text.lower() == "true"


def parse_faults(text: str) -> dict[str, dict[str, float]]:
    """``uav_2:1200,uav_3:900:battery`` -> ``{"uav_2": {"fail_at_s": 1200.0}, "uav_3": {"battery_fault_at_s": 900.0}}``."""
    faults: dict[str, dict[str, float]] = {}
    for item in _ids(text):
        parts = item.split(":")
        if len(parts) not in (2, 3) or not parts[0]:
            raise FleetError(f"fail: {item!r} is not UAV:SECONDS[:KIND]")
        kind = parts[2] if len(parts) == 3 else "fail"
        if kind not in _FAULT_KINDS:
            raise FleetError(f"fail: {item!r}: kind {kind!r} is not one of {', '.join(_FAULT_KINDS)}")
        at = _number(float, "fail", parts[1])
        if not (math.isfinite(at) and at >= 0):
            raise FleetError(f"fail: {item!r}: seconds must be >= 0")
        faults.setdefault(parts[0], {})[_FAULT_KINDS[kind]] = at
    return faults


def scenario_path(args: FleetArgs) -> str:
    """``args.scenario_file``; for a SITL fleet without one, the ``/**`` ``scenario_file`` of its
    params file (a relative one is taken from the folder above the file's ``config/``); "" = built-in."""
    if args.scenario_file or args.backend != "mavlink" or not args.sitl_config:
        return args.scenario_file
    named = str(sitl_section(args.sitl_config, "/**").get("scenario_file", ""))
    if not named or Path(named).is_absolute():
        return named
    return str(Path(args.sitl_config).absolute().parent.parent / named)


def fleet_scenario(args: FleetArgs) -> Scenario:
    """The scenario named by ``args`` (raises :class:`ScenarioError` with the file and field)."""
    path = scenario_path(args)
    return load_scenario(path) if path else load_default_scenario()


def flown_uavs(args: FleetArgs, scenario: Scenario) -> list[str]:
    """The ids of the UAVs to fly, checked against the scenario and the faults."""
    known = [u.id for u in scenario.uavs]
    if args.uav_ids:
        unknown = [u for u in args.uav_ids if u not in known]
        if unknown:
            raise FleetError(f"uavs: {', '.join(unknown)} not in scenario {scenario.name!r} (known: {', '.join(known)})")
        ids = [u for u in known if u in args.uav_ids]
    else:
        if args.count > len(known):
            raise FleetError(f"count: {args.count} but scenario {scenario.name!r} has {len(known)} UAVs")
        ids = known[:args.count] if args.count else known
    strays = [u for u in args.faults if u not in ids]
    if strays:
        raise FleetError(f"fail: {', '.join(strays)} not among the flown UAVs ({', '.join(ids)})")
    return ids


def fleet_scenario_file(args: FleetArgs, scenario: Scenario, folder: Path) -> str:
    """The scenario file every node reads: ``args.scenario_file``, or, when only some UAVs fly, a
    copy of the scenario with those UAVs alone written to ``folder``."""
    ids = flown_uavs(args, scenario)
    if ids == [u.id for u in scenario.uavs]:
        return scenario_path(args)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{scenario.name}-{'-'.join(ids)}.yaml"
    subset = replace(scenario, uavs=tuple(u for u in scenario.uavs if u.id in ids))
    save_scenario(subset, path, header=f"{scenario.name} flown by {', '.join(ids)} (written by the fleet runner)")
    return str(path)


def sitl_section(path: str, key: str, required: bool = False) -> dict:
    """The ``key: ros__parameters`` of a SITL params file ({} when absent and not ``required``)."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise FleetError(f"{path}: cannot read: {e}") from None
    try:
        return dict(data[key]["ros__parameters"])
    except (KeyError, TypeError):
        if required:
            raise FleetError(f"{path}: no {key}: ros__parameters section") from None
        return {}


def sitl_parameters(path: str, uav_id: str) -> dict:
    """The ``/<uav_id>/uav_proxy`` parameters of a SITL params file."""
    return sitl_section(path, f"/{uav_id}/uav_proxy", required=True)


def _sitl_node_parameters(args: FleetArgs, name: str) -> dict:
    """The ``/<name>`` section of a SITL fleet's params file ({} for a sim fleet)."""
    return sitl_section(args.sitl_config, f"/{name}") if args.backend == "mavlink" else {}


def run_key_file(key_file: str) -> str:
    """The key file the nodes get: ``key_file``, a fresh one for ``auto``, "" (unsigned) for ``none``."""
    if key_file == "auto":
        path = Path(tempfile.mkdtemp(prefix="uav_fleet_key_")) / "fleet.key"
        generate_key_file(path, "run")
        return str(path)
    return "" if key_file in ("", "none") else key_file


def clock_topic(namespace: str) -> str:
    """The fleet's simulated clock: ``/clock`` at the root, ``/<namespace>/clock`` in a namespace."""
    return "/" + "/".join(p for p in (namespace.strip("/"), "clock") if p)


def fleet_nodes(args: FleetArgs, scenario: Scenario, scenario_file: str, base_namespace: str = "") -> list[NodeEntry]:
    """Every node of the fleet, in start order (the recorder first, so it misses nothing and is
    stopped last); ``scenario_file`` is what the nodes read (:func:`fleet_scenario_file`).
    ``base_namespace`` is the one the fleet is started under (a launch file's pushed namespace):
    the node namespaces stay relative to it, the ``/clock`` remapping includes it."""
    nodes = [replace(n, parameters={**n.parameters, **args.node_parameters.get(n.executable, {})})
             for n in _fleet_nodes(args, scenario, scenario_file) if args.runs(n.executable)]
    clock = clock_topic(f"{base_namespace.strip('/')}/{args.namespace}")
    remap = (("/clock", clock),) if clock != "/clock" and args.backend == "sim" else ()
    return [replace(n, remappings=remap if n.executable != "web_view" else (),
                    respawn=args.respawn and n.executable in SUPERVISED,
                    respawn_delay_s=args.respawn_delay_s if args.respawn and n.executable in SUPERVISED else 0.0)
            for n in nodes]


def fresh_start(entries: list[NodeEntry], base_namespace: str = "") -> list[NodeEntry]:
    """``entries`` as started by a supervisor: the state of each node given ``new_mission`` is
    forgotten now, and the node is given ``new_mission: false``, so that its restarts resume."""
    out = []
    for e in entries:
        if e.parameters.get("new_mission"):
            forget(str(e.parameters["mission_id"]), e.full_name(base_namespace))
            e = replace(e, parameters={**e.parameters, "new_mission": False})
        out.append(e)
    return out


def _fleet_nodes(args: FleetArgs, scenario: Scenario, scenario_file: str) -> list[NodeEntry]:
    ids = flown_uavs(args, scenario)
    sim = args.backend == "sim"
    key_file = run_key_file(args.key_file)
    common = {"use_sim_time": sim and args.runs("sim_clock"), "scenario_file": scenario_file,
              **({"key_file": key_file} if key_file else {}),
              **({"mission_id": args.mission_id, "new_mission": args.new_mission} if args.mission_id else {}),
              **({"state_dir": args.state_dir} if args.state_dir else {})}
    ns = args.namespace
    nodes = [NodeEntry("recorder", "recorder", ns, {**common, "bag_path": args.record})] if args.record else []
    if sim:
        clock = {k: v for k, v in common.items() if k in ("mission_id", "new_mission", "state_dir")}
        nodes.append(NodeEntry("sim_clock", "sim_clock", ns, {**clock, "time_scale": float(args.time_scale)}))
    cap = {"generations": args.generations} if args.generations is not None else {}
    nodes.append(NodeEntry("planner", "planner", ns, {**common, **_sitl_node_parameters(args, "planner"),
                                                      "seed": int(args.seed), **cap}))
    for uav_id in ids:
        if sim:
            params = {"uav_id": uav_id, "backend": "sim", "status_rate_hz": float(args.status_rate_hz),
                      **args.faults.get(uav_id, {})}
        else:
            params = {**sitl_parameters(args.sitl_config, uav_id), "uav_id": uav_id, "backend": "mavlink"}
        nodes.append(NodeEntry("uav_proxy", "uav_proxy", f"{ns}/{uav_id}" if ns else uav_id, {**common, **params}))
    nodes.append(NodeEntry("coordinator", "coordinator", ns, {**common, **_sitl_node_parameters(args, "coordinator")}))
    if args.web_port is not None:  # on wall time: the page's mission times come from the messages' stamps
        nodes.append(NodeEntry("web_view", "web_view", ns, {"scenario_file": scenario_file,
                                                            "port": int(args.web_port)}))
    return nodes
