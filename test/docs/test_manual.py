"""The manual (README.md, docs/) is current, its links hold and it builds strict.

The generated parts (parameter tables, message reference, config/planner.yaml) must equal what
``scripts/gen_docs.py`` writes from the code; every relative link and anchor must resolve; the
scenario tables' defaults must be the core's; the shipped params files must name only declared
parameters with valid values; user docs carry no development notes.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
#: Pages other branches add (listed, commented out, in mkdocs.yml's nav): the README may link them.
PENDING_PAGES = {"launch.md", "campaign.md", "security.md"}
#: What user docs must not contain (development notes, not a user's business).
DEV_NOTES = re.compile(r"issue [0-9]+|this session|last session|previous session|[0-9]{2}:[0-9]{2} UTC"
                       r"|heavy[.]lock|at load [0-9]|/work/|\.\./shared", re.I)


def _gen_docs():
    spec = importlib.util.spec_from_file_location("gen_docs", ROOT / "scripts" / "gen_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_tables_and_planner_yaml_are_current() -> None:
    stale = [str(p.relative_to(ROOT)) for p in _gen_docs().stale()]
    assert stale == [], f"stale generated docs, run: python scripts/gen_docs.py ({stale})"


def test_every_node_page_holds_its_generated_parameter_table() -> None:
    gen = _gen_docs()
    for node in gen.NODES:
        names = [p.name for p in gen.parameters(node)]
        text = "".join(p.read_text() for p in PAGES if f"<!-- gen:params {node} -->" in p.read_text())
        assert text, f"no page has the parameter table of {node}"
        assert all(f"| `{n}` |" in text for n in names), node


def test_every_node_class_with_parameters_is_in_the_generator() -> None:
    import importlib
    import inspect

    gen = _gen_docs()
    listed = {(module, name) for module, name in gen.NODES.values()}
    found = set()
    for path in sorted((ROOT / "uav_fleet_planner" / "nodes").glob("*.py")):
        if "PARAMETERS = (" not in path.read_text():
            continue
        module = importlib.import_module(f"uav_fleet_planner.nodes.{path.stem}")
        found |= {(module.__name__, name) for name, cls in inspect.getmembers(module, inspect.isclass)
                  if cls.__module__ == module.__name__ and "PARAMETERS" in vars(cls)}
    assert found and found <= listed, f"add to scripts/gen_docs.py NODES and a node page: {sorted(found - listed)}"


def test_the_staleness_check_sees_an_edited_table(tmp_path, monkeypatch) -> None:
    gen = _gen_docs()
    page = tmp_path / "page.md"
    page.write_text("<!-- gen:params sim_clock -->\n| stale |\n<!-- /gen -->\n")
    monkeypatch.setattr(gen, "DOCS", tmp_path)
    monkeypatch.setattr(gen, "PLANNER_YAML", tmp_path / "planner.yaml")
    monkeypatch.setattr(gen, "ROOT", tmp_path)
    assert set(gen.stale()) == {page, tmp_path / "planner.yaml"}
    assert gen.main([]) == 0
    assert gen.stale() == [] and "`time_scale`" in page.read_text()


def test_every_message_and_service_is_in_the_reference() -> None:
    text = (DOCS / "messages.md").read_text()
    files = [*ROOT.glob("msg_defs/msg/*.msg"), *ROOT.glob("msg_defs/srv/*.srv")]
    assert files and all(f"### {f.stem}\n" in text for f in files)


def _slug(heading: str) -> str:
    """The anchor MkDocs' toc extension gives a heading (its default slugify)."""
    text = re.sub(r"[`*_\[\]()]", "", heading.strip()).lower()
    text = re.sub(r"[^\w\s-]", "", text)
    return re.sub(r"[-\s]+", "-", text).strip("-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    return {_slug(m[1]) for m in re.finditer(r"^#{1,6} (.+)$", text, re.M)}


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    return [m[1] for m in LINK.finditer(text) if not re.match(r"[a-z]+:", m[1])]


def test_every_relative_link_and_anchor_resolves() -> None:
    broken = []
    for path in [ROOT / "README.md", *PAGES]:
        for link in _links(path):
            target, _, anchor = link.partition("#")
            dest = (path.parent / target).resolve() if target else path
            if not dest.exists():
                if path.name == "README.md" and dest.parent == DOCS and dest.name in PENDING_PAGES:
                    continue
                broken.append(f"{path.relative_to(ROOT)}: {link}")
            elif path.parent != ROOT and DOCS not in dest.parents and dest != path:
                broken.append(f"{path.relative_to(ROOT)}: {link} leaves docs/")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                broken.append(f"{path.relative_to(ROOT)}: {link} (no such heading)")
    assert broken == []


def test_the_link_check_finds_a_broken_link_and_anchor(tmp_path) -> None:
    page = tmp_path / "a.md"
    page.write_text("# Top\n\n## Two words\n\n[ok](#two-words) [bad](#three) [gone](b.md)\n")
    assert _anchors(page) == {"top", "two-words"}
    assert _links(page) == ["#two-words", "#three", "b.md"]


def test_user_docs_carry_no_development_notes() -> None:
    found = [f"{p.relative_to(ROOT)}: {m[0]}" for p in [ROOT / "README.md", *PAGES]
             for m in DEV_NOTES.finditer(p.read_text())]
    assert found == []


def test_the_readme_is_a_front_door() -> None:
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    for part in ("```mermaid", "ros2 launch uav_fleet_planner fleet_sim.launch.py", "make demo", "make test",
                 "uav-fleet plan", "## Citation", "Apache-2.0", "docs/benchmarks.md", "docs/sitl.md"):
        assert part in text, part


def test_the_readme_python_example_runs(tmp_path) -> None:
    code = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)[1]
    assert len(code.strip().splitlines()) <= 6
    code = code.replace("generations=20", "generations=2")  # the same calls, a shorter search
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    assert re.search(r"^uav_1 reads \d+ sensors; \d+ abandoned in all$", run.stdout, re.M), run.stdout


def _table_defaults(section: str) -> dict[str, str]:
    """field -> default column of the scenario page's table under ``### section``."""
    text = (DOCS / "scenarios.md").read_text().split(f"### {section}\n", 1)[1].split("\n#", 1)[0]
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) >= 3 and cells[0].startswith("`"):
            for name in re.findall(r"`([\w.]+)`", cells[0]):
                rows[name] = cells[2]
    return rows


def test_the_scenario_tables_give_the_cores_defaults() -> None:
    from uav_fleet_planner.core.scenario import HoverModel, Scenario, Sensor, Uav

    def defaults(cls) -> dict[str, object]:
        return {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}

    top = _table_defaults("Top level")
    expected = {"link_range_m": Scenario.__dataclass_fields__["link_range_m"].default,
                **{f"hover.{k}": v for k, v in defaults(HoverModel).items()}}
    checked = [(top, expected), (_table_defaults("`uavs[i]`"), defaults(Uav)),
               (_table_defaults("`sensors[i]`"), defaults(Sensor))]
    for table, fields in checked:
        for name, default in fields.items():
            assert name in table, f"{name} missing from docs/scenarios.md"
            shown = table[name]
            if default is None:
                assert shown == "absent", name
            elif isinstance(default, bool):
                assert shown == str(default).lower(), name
            else:
                assert float(shown) == float(default), f"{name}: docs say {shown}, the core {default}"


def _config_sections() -> list[tuple[str, str, dict]]:
    """(file, node executable, parameters) of every node section of the shipped params files."""
    out = []
    for path in sorted((ROOT / "config").glob("*.yaml")):
        for key, body in yaml.safe_load(path.read_text()).items():
            node = key.rstrip("/").rsplit("/", 1)[-1]
            out.append((path.name, node, body["ros__parameters"]))
    return out


def test_the_shipped_params_files_set_only_declared_parameters_within_range() -> None:
    gen = _gen_docs()
    shared = {p.name: p for p in gen.parameters("state")}
    every = {n: {p.name: p for p in gen.parameters(n)} for n in gen.NODES if n != "state"}
    problems = []
    for file, node, values in _config_sections():
        declared = ({k: v for rows in every.values() for k, v in rows.items()} if node == "**"
                    else {**every.get(node, {}), **shared})
        for name, value in values.items():
            if name in ("use_sim_time", "signing_key"):
                continue
            p = declared.get(name)
            if p is None:
                problems.append(f"{file}: {node}: {name} is not a parameter of it")
                continue
            kind = float if isinstance(p.default, float) else type(p.default)
            if not isinstance(value, kind) and not (kind is float and isinstance(value, int)):
                problems.append(f"{file}: {node}: {name}: {value!r} is not a {kind.__name__}")
            elif p.low is not None and not p.low <= value <= p.high:
                problems.append(f"{file}: {node}: {name}: {value!r} outside [{p.low}, {p.high}]")
            elif p.choices and value not in p.choices:
                problems.append(f"{file}: {node}: {name}: {value!r} not one of {p.choices}")
    assert problems == []


def test_the_planner_yaml_is_the_planners_defaults_and_help_says_the_same() -> None:
    from uav_fleet_planner.core.search.settings import SearchSettings
    from uav_fleet_planner.nodes.parameters import usage

    gen = _gen_docs()
    (values,) = [v for f, n, v in _config_sections() if f == "planner.yaml"]
    rows = gen.parameters("planner")
    assert values == {p.name: p.default for p in rows}
    assert (values["population"], values["generations"]) == (SearchSettings().population, SearchSettings().generations)
    text = usage("planner", "", rows)
    assert all(f"  {p.name} ({type(p.default).__name__}, default {p.default!r})" in text for p in rows)


def test_mkdocs_builds_the_manual_strict(tmp_path) -> None:
    pytest.importorskip("mkdocs", reason="MkDocs is not installed (requirements/docs.txt)")
    pytest.importorskip("material", reason="mkdocs-material is not installed (requirements/docs.txt)")
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "site" / "nodes" / "planner" / "index.html").exists()
