"""Authentication tags of the messages that change the mission, as MAVLink 2 signing does for a link.

A message carries, besides its content, the id of the fleet key that signed it, who signed it
(the sender), a wall-clock timestamp, a counter that grows with every message the sender signs,
and the tag: HMAC-SHA256 with the fleet key over the message serialized with its tag blank (so
the key id, sender, timestamp and counter are covered too). A receiver refuses a message with
no tag, a key id it does not hold, a wrong tag, a timestamp more than ``window_s`` from its own
clock, or a counter not above the last one it took from that sender on that stream (a replay).
The counter starts at the wall clock in microseconds, so it keeps growing across restarts.

The key file is text: one key a line, ``<key id> <64 hex digits>``; ``#`` starts a comment.
The first key signs, every key verifies, so a key is rotated by putting the new one first and
dropping the old one once every node has been restarted with the new file.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import string
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .errors import ConfigError

#: Seconds a message's timestamp may be from the receiver's clock (either way).
DEFAULT_WINDOW_S = 30.0
TAG_BYTES = 32


class AuthError(ConfigError):
    """A key file that cannot be used (its message names the file and the line, never the key)."""


@dataclass(frozen=True)
class FleetKey:
    """A 32-byte fleet key and its id; its repr never shows the key."""

    key_id: str
    secret: bytes

    def __post_init__(self) -> None:
        if not self.key_id or any(c.isspace() for c in self.key_id):
            raise ValueError("a key id is one word")
        if len(self.secret) != 32:
            raise ValueError("a fleet key is 32 bytes")

    def __repr__(self) -> str:
        return f"FleetKey({self.key_id!r}, <hidden>)"


@dataclass(frozen=True)
class KeyRing:
    """The keys a node holds: ``keys[0]`` signs, all of them verify."""

    keys: tuple[FleetKey, ...]

    def __post_init__(self) -> None:
        if not self.keys:
            raise ValueError("a key ring holds at least one key")
        if len({k.key_id for k in self.keys}) != len(self.keys):
            raise ValueError("key ids repeat")

    @property
    def signing(self) -> FleetKey:
        return self.keys[0]

    def get(self, key_id: str) -> FleetKey | None:
        return next((k for k in self.keys if k.key_id == key_id), None)


def load_keys(path: str | Path) -> KeyRing:
    """The key ring in file ``path``; raises :class:`AuthError` naming what is wrong."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise AuthError(f"key file {p}: {e.strerror or e}") from None
    keys = []
    for n, line in enumerate(text.splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        if len(words) != 2 or len(words[1]) != 64 or not all(c in string.hexdigits for c in words[1]):
            raise AuthError(f"key file {p}, line {n}: expected '<key id> <64 hex digits>'")
        keys.append(FleetKey(words[0], bytes.fromhex(words[1])))
    try:
        return KeyRing(tuple(keys))
    except ValueError as e:
        raise AuthError(f"key file {p}: {'no key' if not keys else e}") from None


def generate_key_file(path: str | Path, key_id: str | None = None) -> FleetKey:
    """Write a new key file at ``path`` (mode 0600) with one fresh random key; returns it."""
    key = FleetKey(key_id or f"k{int(time.time())}", secrets.token_bytes(32))
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write("# uav_fleet_planner fleet key: '<key id> <64 hex digits>' a line; the first signs\n")
        f.write(f"{key.key_id} {key.secret.hex()}\n")
    return key


@dataclass(frozen=True)
class Tag:
    """The authentication fields of one message."""

    key_id: str
    sender: str
    timestamp_ns: int
    counter: int
    tag: bytes


def mac(key: FleetKey, payload: bytes) -> bytes:
    """HMAC-SHA256 of ``payload`` (the serialized message with its tag blank)."""
    return hmac.new(key.secret, payload, hashlib.sha256).digest()


class Signer:
    """Signs the messages of one sender: key id, sender, timestamp and counter, then the tag."""

    def __init__(self, ring: KeyRing, sender: str, clock: Callable[[], int] = time.time_ns) -> None:
        self.ring, self.sender, self._clock = ring, sender, clock
        self._counter = clock() // 1000

    def fields(self) -> tuple[str, str, int, int]:
        """The next message's (key id, sender, timestamp ns, counter); the tag comes from :meth:`tag`."""
        now = self._clock()
        self._counter = max(self._counter + 1, now // 1000)
        return self.ring.signing.key_id, self.sender, now, self._counter

    def tag(self, payload: bytes) -> bytes:
        return mac(self.ring.signing, payload)


class Verifier:
    """Checks the tags of the messages one node receives and counts what it refuses, by kind."""

    def __init__(self, ring: KeyRing, window_s: float = DEFAULT_WINDOW_S,
                 clock: Callable[[], int] = time.time_ns) -> None:
        self.ring, self.window_s, self._clock = ring, window_s, clock
        self._last: dict[tuple[str, str], int] = {}  # (sender, stream) -> last counter taken
        self.refused: Counter[str] = Counter()
        self.accepted = 0

    def check(self, stream: str, tag: Tag, payload: bytes) -> str | None:
        """Why the message on ``stream`` with ``tag`` over ``payload`` is refused, or None (then
        its counter is taken)."""
        why = self._why(stream, tag, payload)
        if why is None:
            self._last[(tag.sender, stream)] = tag.counter
            self.accepted += 1
        else:
            self.refused[why.split(":", 1)[0]] += 1
        return why

    def _why(self, stream: str, tag: Tag, payload: bytes) -> str | None:
        if not tag.key_id or not tag.tag:
            return "missing: no authentication tag"
        key = self.ring.get(tag.key_id)
        if key is None:
            return f"unknown key: key id {tag.key_id!r}"
        if len(tag.tag) != TAG_BYTES or not hmac.compare_digest(mac(key, payload), tag.tag):
            return f"wrong: the tag from {tag.sender!r} does not match"
        age_ns = self._clock() - tag.timestamp_ns
        if abs(age_ns) > self.window_s * 1e9:
            age_s = age_ns * 1e-9
            return (f"stale: timestamp {abs(age_s):.1f} s {'old' if age_s > 0 else 'ahead'} "
                    f"(window {self.window_s:g} s)")
        last = self._last.get((tag.sender, stream))
        if last is not None and tag.counter <= last:
            return f"replayed: counter {tag.counter} from {tag.sender!r}, not above {last}"
        return None

    def summary(self) -> str:
        """"N accepted, M refused (kind n, ...)" for /diagnostics."""
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(self.refused.items()))
        return f"{self.accepted} accepted, {sum(self.refused.values())} refused" + (f" ({kinds})" if kinds else "")
