"""docs/launch.md and the ``ros`` tests cannot drift: every command of the page's ``bash`` blocks
is a string of a test of this folder, and each test checks (``documented``) that the command it
runs is on the page as written. Runs without the ROS tools too."""

from __future__ import annotations

import ast
from pathlib import Path


def test_every_command_of_the_page_is_run_by_a_test(page_commands: list[str]) -> None:
    strings = {node.value for path in Path(__file__).parent.glob("test_*.py")
               for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.Constant)
               and isinstance(node.value, str)}
    assert len(page_commands) > 20, page_commands
    missing = [c for c in page_commands if c not in strings]
    assert not missing, f"commands of docs/launch.md that no test runs: {missing}"


def test_the_readme_quick_start_is_on_the_page(page_commands: list[str]) -> None:
    """Every ``ros2`` command of the README's bash blocks is one of the page's (so a test runs it)."""
    import re

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    lines = [re.sub(r"\s+", " ", line.split(" #")[0].strip()) for block in re.findall(r"```bash\n(.*?)```", readme, re.S)
             for line in block.replace("\\\n", " ").splitlines()]
    ros2 = [line for line in lines if line.startswith("ros2 ") and "fleet_sitl" not in line and "__ns" not in line]
    assert ros2, "the README shows no ros2 command"
    assert not [c for c in ros2 if c not in page_commands], [c for c in ros2 if c not in page_commands]
