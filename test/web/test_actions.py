"""The page's actions: the desk's checks (ROS-free), and POST /action on a real PushServer on loopback."""

from __future__ import annotations

import asyncio
import json
import threading

import aiohttp
import pytest

from uav_fleet_planner.web.actions import (
    ACTIONS, ActionDesk, ActionRequest, Answer, CallsUnderway, TokenGate, action_text, log_line, mission_clock)
from uav_fleet_planner.web.server import PushServer

UAVS = ("uav_1", "uav_2")
HOST = "127.0.0.1:8080"


def _check(desk: ActionDesk, body, content_type: str = "application/json", origin: str | None = None,
           host: str = HOST) -> tuple[ActionRequest, Answer | None]:
    raw = body if isinstance(body, bytes) else json.dumps(body).encode()
    return desk.check(raw, content_type, origin, host, "127.0.0.1", wall=0.0)


def test_without_a_token_only_a_same_site_json_action_for_a_known_uav_from_loopback_passes() -> None:
    desk = ActionDesk(UAVS, TokenGate(required=False))
    asked, refusal = _check(desk, {"action": "confirm_swap", "uav": "uav_2"})
    assert refusal is None and (asked.action, asked.uav_id, asked.origin) == ("confirm_swap", "uav_2", "127.0.0.1")
    bad = {
        "form": ({"action": "confirm_swap", "uav": "uav_1"}, "text/plain", None, HOST, 415, "application/json"),
        "other site": ({"action": "confirm_swap", "uav": "uav_1"}, "application/json", "http://evil.example", HOST,
                       403, "another site (http://evil.example)"),
        "rebound name": ({"action": "confirm_swap", "uav": "uav_1"}, "application/json", "http://evil.example:8080",
                         "evil.example:8080", 403, "only a page opened on loopback"),
        "not json": (b"{nope", "application/json", None, HOST, 400, "a JSON object"),
        "a list": ([1, 2], "application/json", None, HOST, 400, "a JSON object"),
        "unknown action": ({"action": "launch", "uav": "uav_1"}, "application/json", None, HOST, 400,
                           "unknown action 'launch' (known: confirm_swap)"),
        "unknown uav": ({"action": "confirm_swap", "uav": "uav_9"}, "application/json", None, HOST, 400,
                        "unknown UAV 'uav_9' (the scenario's: uav_1, uav_2)"),
    }
    for case, (body, ctype, origin, host, status, text) in bad.items():
        _, refusal = _check(desk, body, ctype, origin, host)
        assert refusal is not None and refusal.status == status and text in refusal.message, (case, refusal)
        assert refusal.refused and not refusal.ok
    assert (desk.accepted, desk.refused) == (1, len(bad))
    _, refusal = _check(desk, {"action": "confirm_swap", "uav": "uav_1"}, host="[::1]:8080")
    assert refusal is None, "[::1] is loopback"


def test_with_a_token_a_missing_or_wrong_one_is_refused_and_the_right_one_passes_from_anywhere() -> None:
    gate = TokenGate(required=True)
    assert gate.token and len(gate.token) >= 32 and TokenGate(required=True).token != gate.token
    desk = ActionDesk(UAVS, gate)
    ask = {"action": "confirm_swap", "uav": "uav_1"}
    wrong = gate.token[:-1] + ("y" if gate.token.endswith("x") else "x")  # one character off, never the token
    for token, text in ((None, "no token"), ("", "no token"), (7, "no token"), (wrong, "wrong token")):
        _, refusal = _check(desk, {**ask, **({} if token is None else {"token": token})}, host="10.0.0.5:8080")
        assert refusal is not None and refusal.status == 403 and refusal.message.startswith(text), (token, refusal)
    _, refusal = _check(desk, {**ask, "token": gate.token}, host="10.0.0.5:8080")
    assert refusal is None, "with the token a page opened by any host name may act"
    assert (desk.accepted, desk.refused) == (1, 4)


def test_the_log_line_names_the_action_origin_outcome_mission_time_and_wall_clock() -> None:
    asked = ActionRequest("confirm_swap", "uav_1", "10.0.0.7", wall=86400.0 + 3661.0)
    line = log_line(asked, Answer(True, "uav_1: battery swap confirmed"), 125.4)
    assert line == ("action confirm_swap for uav_1 from 10.0.0.7: uav_1: battery swap confirmed "
                    "(at T+00:02:05, wall clock 1970-01-02T01:01:01Z)")
    assert action_text(asked, Answer(False, "not on the dock")) == \
        "action confirm_swap for uav_1 from 10.0.0.7: not done: not on the dock"
    assert action_text(ActionRequest("", "", "10.0.0.8", 0.0), Answer(False, "wrong token", 403)) == \
        "action ? for ? from 10.0.0.8: refused: wrong token"
    assert mission_clock(None) == "T+?"


def test_a_call_under_way_ends_once_answered_failed_or_overdue_whichever_comes_first() -> None:
    """Three calls made at 10 s with a 5 s timeout: one answered, one failed, one left; past 15 s
    the one left is overdue (504), and an answer arriving after that changes nothing."""
    calls = CallsUnderway(5.0)
    asked = {h: ActionRequest("confirm_swap", f"uav_{h}", "127.0.0.1", 0.0) for h in (1, 2, 3)}
    for h, a in asked.items():
        calls.start(h, a, print, f"uav_{h}/uav_proxy/confirm_swap", 10.0)
    assert len(calls) == 3 and calls.overdue(15.0) == []  # at the deadline, not past it
    call, answer = calls.answered(1, True, "")
    assert call.asked == asked[1] and answer == Answer(True, "(no message)")
    call, answer = calls.failed(2, "cancelled")
    assert answer == Answer(False, "uav_2/uav_proxy/confirm_swap failed: cancelled", 502)
    assert calls.answered(1, True, "again") is None  # answered once only
    [(handle, call, answer)] = calls.overdue(15.01)
    assert (handle, call.asked) == (3, asked[3])
    assert answer == Answer(False, "no answer from uav_3/uav_proxy/confirm_swap within 5 s", 504)
    assert calls.answered(3, True, "late") is None and calls.failed(3, "late") is None and len(calls) == 0
    with pytest.raises(ValueError, match="action timeout must be > 0 s"):
        CallsUnderway(0.0)


def test_an_action_row_must_name_a_relative_service() -> None:
    row = ACTIONS["confirm_swap"]
    assert row.service == "uav_proxy/confirm_swap" and row.page() == {
        "name": "confirm_swap", "label": "swapped", "service": row.service, "when": "turnaround:"}
    with pytest.raises(ValueError, match="relative"):
        type(row)("x", "x", "/uav_1/x", "x")


# -- POST /action on a real server ------------------------------------------------------------------


class Node:
    """The node's side of the server (another thread, as the executor's): what it heard, its replies."""

    def __init__(self) -> None:
        self.heard: list[tuple[ActionRequest, Answer | None]] = []

    def on_action(self, asked: ActionRequest, refusal: Answer | None, reply) -> None:
        self.heard.append((asked, refusal))
        if reply is not None:
            threading.Thread(target=reply, args=(Answer(True, f"{asked.uav_id}: battery swap confirmed"),)).start()


@pytest.fixture(params=["loopback", "token"])
def served(request):
    node = Node()
    desk = ActionDesk(UAVS, TokenGate(required=request.param == "token"))
    s = PushServer("127.0.0.1", 0, warn=lambda text: None, info=lambda text: None, desk=desk,
                   on_action=node.on_action)
    s.start()
    try:
        yield s, desk, node
    finally:
        s.stop()


async def _post(url: str, body, **kw) -> tuple[int, dict]:
    async with aiohttp.ClientSession() as session, session.post(url, **({"json": body} | kw)) as r:
        return r.status, await r.json()


def test_post_action_is_refused_or_routed_and_every_one_reaches_the_node(served) -> None:
    server, desk, node = served
    url = server.url + "action"
    ask = {"action": "confirm_swap", "uav": "uav_1"}
    if desk.gate.token:
        status, body = asyncio.run(_post(url, ask))
        assert (status, body["ok"]) == (403, False) and body["message"].startswith("no token"), body
        status, body = asyncio.run(_post(url, {**ask, "token": "guess"}))
        assert status == 403 and body["message"].startswith("wrong token"), body
        ask["token"] = desk.gate.token
    status, body = asyncio.run(_post(url, None, data="action=confirm_swap", headers={"Content-Type": "text/plain"}))
    assert status == 415 and not body["ok"], body
    status, body = asyncio.run(_post(url, {**ask, "uav": "uav_7"}))
    assert status == 400 and "unknown UAV 'uav_7'" in body["message"], body
    status, body = asyncio.run(_post(url, ask))
    assert (status, body) == (200, {"ok": True, "message": "uav_1: battery swap confirmed"})

    refused = 4 if desk.gate.token else 2
    assert [r is None for _, r in node.heard] == [False] * refused + [True], "every request, refused or not"
    assert all(a.origin == "127.0.0.1" for a, _ in node.heard)
    assert (desk.accepted, desk.refused) == (1, refused)


def test_without_a_desk_there_is_no_action_endpoint() -> None:
    s = PushServer("127.0.0.1", 0, warn=lambda text: None, info=lambda text: None)
    s.start()
    try:
        async def post() -> int:
            async with aiohttp.ClientSession() as session, session.post(s.url + "action", json={}) as r:
                return r.status
        assert asyncio.run(post()) in (404, 405)
    finally:
        s.stop()
