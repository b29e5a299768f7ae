"""The authentication tag on the graph: nodes sign what they send and check what they receive.

The rules (HMAC, replay window, counters, the key file) are in :mod:`.core.auth`; this module
encodes a message canonically with its ``auth.tag`` blank, fills in its ``auth`` field, and reports what
a node refused (a throttled WARN line, and the ``<node>: authentication`` entry on
``/diagnostics``). Every node has the parameters ``key_file`` (empty: nothing is signed or
checked, as before, with one warning at start-up) and ``auth_window_s``.
"""

from __future__ import annotations

import struct
import time

from rclpy.node import Node

from uav_fleet_msgs.msg import Auth

from ..core.auth import DEFAULT_WINDOW_S, Signer, Tag, Verifier, load_keys
from .diagnostics import OK, WARN, Diagnostics
from .parameters import Param

PARAMETERS = (
    Param("key_file", "", "Fleet key file ('<key id> <64 hex digits>' a line, the first signs); empty = mission "
          "traffic neither signed nor checked"),
    Param("auth_window_s", DEFAULT_WINDOW_S, "Seconds a signed message's timestamp may be from this node's clock",
          0.1, 86400.0),
)


_SCALARS = {"boolean": "?", "octet": "B", "byte": "B", "char": "B", "uint8": "B", "int8": "b", "uint16": "H",
            "int16": "h", "uint32": "I", "int32": "i", "uint64": "Q", "int64": "q", "float": "f", "double": "d"}


def _encode(value, kind: str, out: list[bytes]) -> None:
    """Append the canonical encoding of ``value`` of rosidl type ``kind`` to ``out``."""
    base = kind.split("<=")[0]
    if base in _SCALARS:
        out.append(value if isinstance(value, bytes) else struct.pack("<" + _SCALARS[base], value))
    elif base in ("string", "wstring"):
        raw = value.encode("utf-8")
        out.append(struct.pack("<I", len(raw)) + raw)
    elif base.startswith("sequence<") or base.endswith("]"):
        item = base[len("sequence<"):-1].split(",")[0] if base.startswith("sequence<") else base[:base.index("[")]
        out.append(struct.pack("<I", len(value)))
        if item in _SCALARS:
            out.append(struct.pack(f"<{len(value)}{_SCALARS[item]}", *value))
        else:
            for v in value:
                _encode(v, item, out)
    else:  # a nested message
        for name, sub in value.get_fields_and_field_types().items():
            _encode(getattr(value, name), sub, out)


def _payload(msg) -> bytes:
    """The message's canonical serialization with its tag blank (what the tag is computed over):
    every field in definition order, little-endian, float32 fields as float32, strings and
    sequences length-prefixed. Not the middleware's CDR bytes, whose alignment padding is not
    always zeroed."""
    tag, msg.auth.tag = msg.auth.tag, []
    try:
        out: list[bytes] = []
        _encode(msg, "", out)
        return b"".join(out)
    finally:
        msg.auth.tag = tag


def signed(msg, signer: Signer):
    """``msg`` with its ``auth`` field filled in by ``signer``."""
    key_id, sender, ts, counter = signer.fields()
    msg.auth = Auth(key_id=key_id, sender=sender, timestamp_ns=ts, counter=counter)
    msg.auth.tag = list(signer.tag(_payload(msg)))
    return msg


class MessageAuth:
    """Signs and checks the ``auth`` field of one node's messages (``key_file``, ``auth_window_s``)."""

    def __init__(self, node: Node, diagnostics: Diagnostics | None = None) -> None:
        self.node, self.diagnostics = node, diagnostics
        path = node.get_parameter("key_file").value
        self.signer = self.verifier = None
        self._reported = 0.0
        if not path:
            node.get_logger().warning("no key_file: mission traffic is neither signed nor checked "
                                      "(anyone on the DDS domain can speak for a UAV)")
            return
        ring = load_keys(path)  # AuthError (a ConfigError): one FATAL line and exit code 2
        self.signer = Signer(ring, node.get_fully_qualified_name())
        self.verifier = Verifier(ring, float(node.get_parameter("auth_window_s").value))
        node.get_logger().info(f"mission traffic signed with key {ring.signing.key_id!r} "
                               f"({len(ring.keys)} key(s) accepted)")
        self._report()

    @property
    def enabled(self) -> bool:
        return self.signer is not None

    def sign(self, msg):
        """``msg`` with its ``auth`` field filled in (unchanged when no key is configured)."""
        return msg if self.signer is None else signed(msg, self.signer)

    def refused(self, stream: str, msg) -> str | None:
        """Why ``msg`` received on ``stream`` (its topic or service) may not be used, or None; a
        refusal is counted, logged (throttled) and on /diagnostics."""
        if self.verifier is None:
            return None
        a = msg.auth
        why = self.verifier.check(stream, Tag(a.key_id, a.sender, int(a.timestamp_ns), int(a.counter),
                                              bytes(a.tag)), _payload(msg))
        if why is not None:
            self.node.get_logger().warning(f"refused {stream}: authentication {why} "
                                           f"({sum(self.verifier.refused.values())} refused so far)",
                                           throttle_duration_sec=1.0)
            self._report()
        elif time.monotonic() - self._reported > 1.0:  # the accepted count, at most once a second
            self._report()
        return why

    def _report(self) -> None:
        self._reported = time.monotonic()
        if self.diagnostics is not None and self.verifier is not None:
            refused = sum(self.verifier.refused.values())
            self.diagnostics.set(WARN if refused else OK, f"authentication: {self.verifier.summary()}",
                                 part="authentication", refused=refused,
                                 **{f"refused_{k.replace(' ', '_')}": n for k, n in self.verifier.refused.items()})
