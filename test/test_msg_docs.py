"""Every field of every interface in msg_defs/ says its unit or meaning in a comment."""

from __future__ import annotations

import re
from pathlib import Path

MSG_DEFS = Path(__file__).resolve().parents[1] / "msg_defs"
CONSTANT = re.compile(r"^\w+ [A-Z_0-9]+=")


def test_every_field_has_a_comment() -> None:
    files = sorted([*MSG_DEFS.glob("msg/*.msg"), *MSG_DEFS.glob("srv/*.srv")])
    assert len(files) >= 14
    bare = [f"{path.name}: {line}" for path in files for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#") and line != "---" and not CONSTANT.match(line)
            and "#" not in line]
    assert bare == []


def test_time_difference_is_defined_as_the_routing_budgets_slack() -> None:
    text = (MSG_DEFS / "msg" / "UavMetrics.msg").read_text()
    assert "endurance - reserve - duration" in text
