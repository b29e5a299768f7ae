"""Write the manual's generated parts from their one source: ``python scripts/gen_docs.py``.

* Between ``<!-- gen:params NODE -->`` and ``<!-- /gen -->`` in ``docs/``: the node's parameter
  table, from its ``PARAMETERS`` (:class:`uav_fleet_planner.nodes.parameters.Param` rows), the
  same rows that declare the parameters and print ``--help``.
* Between ``<!-- gen:messages -->`` and ``<!-- /gen -->``: every interface of ``msg_defs/``,
  its fields, types and comments.
* ``config/planner.yaml``: every planner parameter at its default, commented with its meaning.

``--check`` writes nothing and exits 1 naming every stale part (``make test`` runs the same check).
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MSG_DEFS = ROOT / "msg_defs"
PLANNER_YAML = ROOT / "config" / "planner.yaml"

#: Node executable (or ``state``: the mission-store parameters of every node) -> where its
#: ``Param`` rows are: (module, name of the rows or of the class holding them as ``PARAMETERS``).
NODES = {
    "planner": ("uav_fleet_planner.nodes.planner", "PlannerNode"),
    "uav_proxy": ("uav_fleet_planner.nodes.uav_proxy", "UavProxyNode"),
    "coordinator": ("uav_fleet_planner.nodes.coordinator", "CoordinatorNode"),
    "sim_clock": ("uav_fleet_planner.nodes.sim_clock", "SimClockNode"),
    "recorder": ("uav_fleet_planner.nodes.recorder", "RecorderNode"),
    "web_view": ("uav_fleet_planner.nodes.web_view", "WebViewNode"),
    "state": ("uav_fleet_planner.nodes.state", "STATE_PARAMETERS"),
}

BLOCK = re.compile(r"(<!-- gen:(\w+)(?: (\w+))? -->\n)(.*?)(<!-- /gen -->)", re.S)


def parameters(node: str) -> tuple:
    """The ``Param`` rows of ``node``."""
    module, name = NODES[node]
    rows = getattr(importlib.import_module(module), name)
    return rows if isinstance(rows, tuple) else rows.PARAMETERS


def _value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def _number(x: float) -> str:
    if x == 2**63 - 1:
        return "2^63 − 1"
    return f"{int(x):,}" if float(x).is_integer() else f"{x:g}"


#: The ROS parameter type of a Python default.
ROS_TYPES = {bool: "bool", int: "integer", float: "double", str: "string"}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def params_table(node: str) -> str:
    """The Markdown parameter table of ``node``."""
    rows = ["| parameter | type | default | range / choices | live | meaning |",
            "|---|---|---|---|---|---|"]
    for p in parameters(node):
        limits = (f"[{_number(p.low)}, {_number(p.high)}]" if p.low is not None
                  else ", ".join(f"`{c}`" for c in p.choices))
        rows.append(f"| `{p.name}` | {ROS_TYPES[type(p.default)]} | `{_value(p.default)}` | {limits} | "
                    f"{'' if p.read_only else 'yes'} | {_cell(p.description)} |")
    return "\n".join(rows) + "\n"


LINE = re.compile(r"^(?P<type>\S+)\s+(?P<name>\w+)(?:=(?P<value>\S+))?\s*(?:#\s*(?P<comment>.*))?$")


def interface_section(path: Path) -> str:
    """One interface of msg_defs/: its description, constants and fields as Markdown."""
    kind = "msg" if path.suffix == ".msg" else "srv"
    about: list[str] = []
    parts: list[list[re.Match]] = [[]]
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            if not any(parts[0]) and len(parts) == 1:
                about.append(line.lstrip("# ").strip())
            continue
        if line.strip() == "---":
            parts.append([])
            continue
        m = LINE.match(line.strip())
        if m:
            parts[-1].append(m)
    out = [f"### {path.stem}", "", f"`uav_fleet_msgs/{kind}/{path.stem}`" + (f": {' '.join(about)}" if about else ""), ""]
    titles = ["request", "response"] if kind == "srv" else [""]
    for title, fields in zip(titles, parts):
        if title:
            out += [f"**{title}**", ""]
        consts = [m for m in fields if m["value"] is not None]
        plain = [m for m in fields if m["value"] is None]
        if consts:
            out += ["| constant | type | value | meaning |", "|---|---|---|---|"]
            out += [f"| `{m['name']}` | `{m['type']}` | {m['value']} | {_cell(m['comment'] or '')} |" for m in consts]
            out.append("")
        if plain:
            out += ["| field | type | meaning |", "|---|---|---|"]
            out += [f"| `{m['name']}` | `{m['type']}` | {_cell(m['comment'] or '')} |" for m in plain]
            out.append("")
    return "\n".join(out)


def messages() -> str:
    """Every interface of msg_defs/, messages then services."""
    files = sorted(MSG_DEFS.glob("msg/*.msg")) + sorted(MSG_DEFS.glob("srv/*.srv"))
    return "\n".join(interface_section(f) for f in files)


def planner_yaml() -> str:
    """config/planner.yaml: the planner's parameters at their defaults, each with its meaning."""
    lines = ["# Parameters of the planner node, at the defaults its Param rows declare (the fleet runner,",
             "# the launch files and the demo run the same). Generated by scripts/gen_docs.py: edit the",
             "# Param rows in uav_fleet_planner/nodes/ and regenerate, not this file.",
             "#   ros2 run uav_fleet_planner planner --ros-args --params-file config/planner.yaml",
             "# A quicker first plan on the default scenario: add  -p generations:=20  after the file.",
             "/**/planner:   # /** also matches a planner moved into a namespace (-r __ns:=/fleetA)",
             "  ros__parameters:"]
    for p in parameters("planner"):
        limits = (f" [{_number(p.low)}, {_number(p.high)}]" if p.low is not None
                  else f" ({' | '.join(p.choices)})" if p.choices else "")
        lines.append(f"    {p.name}: {_value(p.default)}   # {p.description}{limits}")
    return "\n".join(lines) + "\n"


def render(text: str) -> str:
    """``text`` with every generated block rewritten."""
    def block(m: re.Match) -> str:
        kind, arg = m[2], m[3]
        if kind == "params":
            body = params_table(arg)
        elif kind == "messages":
            body = messages()
        else:
            raise SystemExit(f"gen_docs: unknown block gen:{kind}")
        return m[1] + body + m[5]
    return BLOCK.sub(block, text)


def outputs() -> dict[Path, str]:
    """Every generated file with the text it should hold."""
    out = {p: render(p.read_text()) for p in sorted(DOCS.rglob("*.md")) if "<!-- gen:" in p.read_text()}
    out[PLANNER_YAML] = planner_yaml()
    return out


def stale() -> list[Path]:
    """The generated files whose text differs from what the generator writes."""
    return [p for p, text in outputs().items() if not p.exists() or p.read_text() != text]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if any part is stale")
    args = parser.parse_args(argv)
    if args.check:
        old = stale()
        for p in old:
            print(f"gen_docs: {p.relative_to(ROOT)} is stale: run python scripts/gen_docs.py", file=sys.stderr)
        return 1 if old else 0
    for p, text in outputs().items():
        if not p.exists() or p.read_text() != text:
            p.write_text(text)
            print(f"gen_docs: wrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
