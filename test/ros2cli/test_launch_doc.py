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
