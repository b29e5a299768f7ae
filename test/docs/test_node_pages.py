"""Each node page's topic and service tables say what the running node really has: every topic it
publishes or subscribes and every service it serves or calls is a row with that type and
direction, every row is something the node has (unless the row says when), and the QoS a row
names is the QoS of the node's own endpoint. The nodes run on a real graph (in process)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from uav_fleet_planner.nodes.coordinator import CoordinatorNode
from uav_fleet_planner.nodes.planner import PlannerNode
from uav_fleet_planner.nodes.sim_clock import SimClockNode
from uav_fleet_planner.nodes.uav_proxy import UavProxyNode
from uav_fleet_planner.nodes.web_view import WebViewNode

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(ROOT / "test" / "nodes" / "fixtures" / "proxy_scenario.yaml")
#: What rclpy gives every node (its log and parameter events): not documented per node.
STANDARD = {"publishes": {"/rosout", "/parameter_events"}, "subscribes": {"/parameter_events"}}
PARAMETER_SERVICES = {"describe_parameters", "get_parameter_types", "get_parameters", "get_type_description",
                      "list_parameters", "set_parameters", "set_parameters_atomically"}
#: A row that holds only in a mode, and the words that say so.
CONDITIONAL = ("in campaign mode", "a fallback plan")
KINDS = ("publishes", "subscribes", "serves", "calls")


def rows(page: str) -> list[dict]:
    """The rows of the page's tables whose first column is ``name``: names, type, kinds, QoS."""
    found, header = [], None
    for line in (ROOT / "docs" / "nodes" / f"{page}.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") else None
        if not cells:
            header = None
        elif cells[0] == "name":
            header = cells
        elif header and not set(cells[0]) <= {"-"}:
            row = dict(zip(header, cells))
            what = row.get("direction", "serves")
            kinds = {k for k in KINDS if k in what}
            found.append({"names": re.findall(r"`([^`]+)`", row["name"]), "type": row["type"].strip("`"),
                          "kinds": kinds, "qos": row.get("QoS", "service"), "optional": any(w in what for w in CONDITIONAL)})
    return found


def matcher(name: str) -> re.Pattern:
    """A documented (relative) name as a pattern of the resolved names it stands for."""
    if name.startswith("/"):
        return re.compile(re.escape(name) + "$")
    body = re.escape(name.removeprefix("~/")).replace("uav_N", r"uav_\d+")
    return re.compile((r".*/uav_proxy/" if name.startswith("~/") else r"(.*/)?") + body + "$")


def plain(type_name: str) -> str:
    return type_name.replace("/msg/", "/").replace("/srv/", "/")


def endpoints(node) -> dict[str, dict[str, str]]:
    """Kind -> {resolved name: type} of what ``node`` has on the graph, rclpy's standard ones left out."""
    name, ns = node.get_name(), node.get_namespace()
    got = {"publishes": node.get_publisher_names_and_types_by_node(name, ns),
           "subscribes": node.get_subscriber_names_and_types_by_node(name, ns),
           "serves": node.get_service_names_and_types_by_node(name, ns),
           "calls": node.get_client_names_and_types_by_node(name, ns)}
    return {kind: {n: plain(types[0]) for n, types in pairs
                   if n not in STANDARD.get(kind, ()) and n.rsplit("/", 1)[-1] not in PARAMETER_SERVICES}
            for kind, pairs in got.items()}


def qos_words(profile) -> str:
    """The page's words for a QoS profile: latched, stream, or reliability and depth."""
    reliable = profile.reliability == ReliabilityPolicy.RELIABLE
    if reliable and profile.durability == DurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 1:
        return "latched"
    if reliable and profile.durability == DurabilityPolicy.VOLATILE and profile.depth == 10:
        return "stream"
    return f"{'RELIABLE' if reliable else 'BEST_EFFORT'}, depth {profile.depth}"


def documented_qos(cell: str, kind: str) -> str | None:
    """What a QoS cell says of a publisher's or a subscription's profile (None: nothing checkable)."""
    base, _, note = cell.partition(" (")
    depth = re.search(r"subscribed with depth (\d+)", note)
    if kind == "subscribes" and depth:
        return f"RELIABLE, depth {depth[1]}" if base == "latched" else None
    base = base.replace(",000", "000")
    if base == "RELIABLE, depth 10":
        return "stream"
    return base if base in ("latched", "stream") or base.startswith(("RELIABLE", "BEST_EFFORT")) else None


def actual_qos(node, topic: str, kind: str) -> str:
    """The node's own profile for ``topic`` (rclpy's objects: the graph does not carry the depth)."""
    (mine,) = [e for e in (node.publishers if kind == "publishes" else node.subscriptions) if e.topic_name == topic]
    words = qos_words(mine.qos_profile)
    if kind == "subscribes" and mine.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL and words != "latched":
        return f"RELIABLE, depth {mine.qos_profile.depth}"
    return words


NODES = {
    "planner": lambda ctx: PlannerNode(context=ctx, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("generations", value=2)]),
    "coordinator": lambda ctx: CoordinatorNode(context=ctx, parameter_overrides=[Parameter("scenario_file", value=SCENARIO)]),
    "uav_proxy": lambda ctx: UavProxyNode(context=ctx, namespace="/uav_1", parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO)]),
    "sim_clock": lambda ctx: SimClockNode(context=ctx),
    "web_view": lambda ctx: WebViewNode(context=ctx, parameter_overrides=[
        Parameter("scenario_file", value=SCENARIO), Parameter("port", value=0)]),
}


@pytest.mark.parametrize("page", list(NODES))
def test_the_node_page_lists_what_the_node_has_on_the_graph(ros_graph, page) -> None:
    node = ros_graph.add(NODES[page](ros_graph.context))
    documented = rows(page)
    assert documented, f"docs/nodes/{page}.md has no topic table"
    got: dict = {}
    assert ros_graph.spin_until(lambda: got.update(endpoints(node)) or got["publishes"], timeout=10)
    problems = []
    for kind, names in got.items():
        for resolved, type_name in names.items():
            hits = [r for r in documented if kind in r["kinds"] and any(matcher(n).match(resolved) for n in r["names"])]
            if not hits:
                problems.append(f"{kind} {resolved} ({type_name}): no row says so")
                continue
            row = hits[0]
            if "/" in row["type"] and plain(row["type"]) != type_name:
                problems.append(f"{resolved}: the page says {row['type']}, the node has {type_name}")
            wanted = documented_qos(row["qos"], kind) if kind in ("publishes", "subscribes") else None
            if wanted and actual_qos(node, resolved, kind) != wanted:
                problems.append(f"{kind} {resolved}: the page says {wanted!r}, the node has "
                                f"{actual_qos(node, resolved, kind)!r}")
    for row in documented:
        for kind in row["kinds"]:
            for name in row["names"]:
                if not row["optional"] and not any(matcher(name).match(n) for n in got[kind]):
                    problems.append(f"the page says it {kind} {name}; the node does not")
    assert problems == [], "\n".join(problems)
