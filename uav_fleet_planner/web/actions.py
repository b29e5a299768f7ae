"""The operator page's actions: what a page may ask of the fleet, who may ask, and the log line.

An action is one row of :data:`ACTIONS`: its name, the button's label, the status ``detail``
(prefix) that shows the button on a UAV's row, and the UAV's ``std_srvs/Trigger`` service that
the node calls (relative to that UAV's namespace, so it resolves beside its other names). A page
asks with ``POST /action``, a JSON object ``{"action": ..., "uav": ..., "token": ...}``.

:class:`ActionDesk` checks a request before anything is called: a JSON body (so a browser asks
the server before sending it from another site), no ``Origin`` of another host, the token where
one is required (:class:`TokenGate`, compared in constant time; where none is, a page opened
by a loopback name), a known action and UAV. A
refusal is an :class:`Answer` with its HTTP status and a one-line reason; refusals are counted.
:class:`CallsUnderway` holds each action let through until its service answers or its deadline
passes, and words the answer either way.
"""

from __future__ import annotations

import json
import secrets
import time
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Iterable
from urllib.parse import urlsplit

#: Hosts that keep the server on this machine.
LOOPBACK = {"127.0.0.1", "localhost", "::1"}
#: Bytes of randomness in a start-up token (as URL-safe base64: 32 characters).
TOKEN_BYTES = 24


@dataclass(frozen=True)
class Action:
    """One operator action: a button on a UAV's row that calls a Trigger service of that UAV."""

    name: str
    label: str  # the button's text
    service: str  # relative to the UAV's namespace, e.g. "uav_proxy/confirm_swap"
    shown_when: str  # the button is shown while the UAV's status detail starts with this

    def __post_init__(self) -> None:
        if not (self.name and self.label and self.service and self.shown_when):
            raise ValueError(f"action {self.name!r}: name, label, service and shown_when must all be given")
        if self.service.startswith(("/", "~")):
            raise ValueError(f"action {self.name!r}: service {self.service!r} must be relative to the UAV's namespace")

    def page(self) -> dict:
        """What the page needs to draw the button."""
        return {"name": self.name, "label": self.label, "service": self.service, "when": self.shown_when}


#: Every action a page may ask for.
ACTIONS: dict[str, Action] = {a.name: a for a in (
    Action("confirm_swap", "swapped", "uav_proxy/confirm_swap", "turnaround:"),
)}


@dataclass(frozen=True)
class ActionRequest:
    """An action as asked (``action`` and ``uav_id`` as given, when refused perhaps unknown)."""

    action: str
    uav_id: str
    origin: str  # the peer's address
    wall: float  # when it was asked, epoch s


@dataclass(frozen=True)
class Answer:
    """The outcome of an action: the service's success and message, or why it was refused."""

    ok: bool
    message: str
    status: int = 200  # as an HTTP status: 200 answered by the service, 4xx refused, 5xx not answered

    @property
    def refused(self) -> bool:
        """Refused by the page's server (never reached a service)."""
        return 400 <= self.status < 500

    def body(self) -> dict:
        return {"ok": self.ok, "message": self.message}


class TokenGate:
    """Whether actions need a token, and the check; the token is made at start-up with ``secrets``."""

    def __init__(self, required: bool, token: str | None = None) -> None:
        self.token = (token or secrets.token_urlsafe(TOKEN_BYTES)) if required else None

    def refusal(self, given: Any) -> str | None:
        """Why ``given`` does not let an action through (None: it does)."""
        if self.token is None:
            return None
        if not isinstance(given, str) or not given:
            return "no token: actions need the token web_view logged at start-up (open the page's URL with ?token=...)"
        if not secrets.compare_digest(given.encode(), self.token.encode()):
            return "wrong token: use the one web_view logged at start-up"
        return None


def _field(body: dict, name: str) -> str:
    value = body.get(name, "")
    return value if isinstance(value, str) else ""


class ActionDesk:
    """Checks the page's action requests; counts what it let through and what it refused."""

    def __init__(self, uav_ids: Iterable[str], gate: TokenGate, actions: dict[str, Action] | None = None) -> None:
        self.uav_ids = tuple(uav_ids)
        self.gate = gate
        self.actions = ACTIONS if actions is None else actions
        self.accepted = 0
        self.refused = 0

    def check(self, raw: bytes, content_type: str, origin_header: str | None, host: str, peer: str,
              wall: float | None = None) -> tuple[ActionRequest, Answer | None]:
        """The request read from a ``POST /action`` body, and its refusal (None: let it through)."""
        wall = time.time() if wall is None else wall
        asked = ActionRequest("", "", peer, wall)
        try:
            body = json.loads(raw) if content_type == "application/json" else None
        except (ValueError, UnicodeDecodeError):
            body = None
        if isinstance(body, dict):
            asked = ActionRequest(_field(body, "action"), _field(body, "uav"), peer, wall)
        refusal = self._refusal(body, content_type, origin_header, host)
        if refusal is not None:
            self.refused += 1
            return asked, refusal
        self.accepted += 1
        return asked, None

    def _refusal(self, body: Any, content_type: str, origin_header: str | None, host: str) -> Answer | None:
        if content_type != "application/json":
            return Answer(False, f"an action is a JSON object sent as application/json, not {content_type or 'no type'}",
                          415)
        if origin_header and urlsplit(origin_header).netloc != host:
            return Answer(False, f"refused a request from another site ({origin_header})", 403)
        if self.gate.token is None and urlsplit(f"//{host}").hostname not in LOOPBACK:
            return Answer(False, f"refused a request for host {host!r}: without a token only a page opened on "
                          "loopback may ask", 403)
        if not isinstance(body, dict):
            return Answer(False, 'an action is a JSON object such as {"action": "confirm_swap", "uav": "uav_1"}', 400)
        why = self.gate.refusal(body.get("token"))
        if why is not None:
            return Answer(False, why, 403)
        name, uav_id = body.get("action"), body.get("uav")
        if name not in self.actions:
            return Answer(False, f"unknown action {name!r} (known: {', '.join(self.actions)})", 400)
        if uav_id not in self.uav_ids:
            return Answer(False, f"unknown UAV {uav_id!r} (the scenario's: {', '.join(self.uav_ids)})", 400)
        return None


@dataclass(frozen=True)
class Call:
    """An action let through, waiting for the answer of its ``service``; ``reply`` takes the answer."""

    asked: ActionRequest
    reply: Callable[[Answer], None]
    service: str
    deadline: float  # monotonic s


class CallsUnderway:
    """The service calls of the actions let through, each until its service answers or
    ``timeout_s`` has passed since it was made, whichever comes first. A call is known by the
    caller's ``handle`` of it (e.g. the service client's future)."""

    def __init__(self, timeout_s: float) -> None:
        if not timeout_s > 0:
            raise ValueError(f"action timeout must be > 0 s, not {timeout_s}")
        self.timeout_s = timeout_s
        self._calls: dict[Hashable, Call] = {}

    def __len__(self) -> int:
        return len(self._calls)

    def start(self, handle: Hashable, asked: ActionRequest, reply: Callable[[Answer], None], service: str,
              now: float) -> None:
        """The call of ``service`` for ``asked`` was made at ``now`` (monotonic s)."""
        self._calls[handle] = Call(asked, reply, service, now + self.timeout_s)

    def answered(self, handle: Hashable, ok: bool, message: str) -> tuple[Call, Answer] | None:
        """The service answered the call: the call and its answer (None: given up on already)."""
        call = self._calls.pop(handle, None)
        return None if call is None else (call, Answer(ok, message or "(no message)"))

    def failed(self, handle: Hashable, why: str) -> tuple[Call, Answer] | None:
        """The call itself failed (or was cancelled): the call and its answer (None: given up on already)."""
        call = self._calls.pop(handle, None)
        return None if call is None else (call, Answer(False, f"{call.service} failed: {why}", 502))

    def overdue(self, now: float) -> list[tuple[Hashable, Call, Answer]]:
        """The calls past their deadline at ``now``, given up on: each handle, call and answer."""
        late = [(h, c) for h, c in self._calls.items() if now > c.deadline]
        for handle, _ in late:
            del self._calls[handle]
        return [(h, c, Answer(False, f"no answer from {c.service} within {self.timeout_s:g} s", 504)) for h, c in late]


def mission_clock(t: float | None) -> str:
    """A mission time as the page shows it, ``T+01:02:03`` (``T+?`` before any)."""
    if t is None:
        return "T+?"
    s = int(t)
    return f"T+{s // 3600:02d}:{s % 3600 // 60:02d}:{s % 60:02d}"


def action_text(asked: ActionRequest, answer: Answer) -> str:
    """The event text of an action and its outcome."""
    what = f"{asked.action or '?'} for {asked.uav_id or '?'}"
    outcome = ("refused: " if answer.refused else "" if answer.ok or answer.status != 200 else "not done: ") + \
        answer.message
    return f"action {what} from {asked.origin}: {outcome}"


def log_line(asked: ActionRequest, answer: Answer, mission_t: float | None) -> str:
    """The node's log line of an action: the event text with its mission time and wall clock."""
    wall = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(asked.wall))
    return f"{action_text(asked, answer)} (at {mission_clock(mission_t)}, wall clock {wall})"
