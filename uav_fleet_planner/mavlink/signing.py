"""MAVLink 2 message signing: key derivation and set-up on a pymavlink connection."""

from __future__ import annotations

import hashlib
import string

from . import mavutil

#: Messages accepted unsigned even with signing on (the spec lets radios inject RADIO_STATUS).
UNSIGNED_ALLOWED = frozenset({mavutil.mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


class SigningKey:
    """A 32-byte MAVLink 2 secret key; its ``repr``/``str`` never show the key."""

    __slots__ = ("_key",)

    def __init__(self, key: bytes):
        if len(key) != 32:
            raise ValueError("a MAVLink signing key is 32 bytes")
        self._key = bytes(key)

    @classmethod
    def from_secret(cls, secret: str | bytes) -> "SigningKey":
        """64 hex digits are the key itself; any other passphrase is hashed with SHA-256."""
        if isinstance(secret, bytes):
            return cls(secret if len(secret) == 32 else hashlib.sha256(secret).digest())
        s = secret.strip()
        if len(s) == 64 and all(c in string.hexdigits for c in s):
            return cls(bytes.fromhex(s))
        return cls(hashlib.sha256(s.encode("utf-8")).digest())

    @property
    def key(self) -> bytes:
        return self._key

    def __repr__(self) -> str:
        return "SigningKey(<hidden>)"

    __str__ = __repr__


def _allow_unsigned(_mav, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ALLOWED


def enable_signing(conn, key: SigningKey, link_id: int = 0) -> None:
    """Sign everything sent on ``conn`` and refuse unsigned or badly signed packets."""
    conn.setup_signing(key.key, sign_outgoing=True, allow_unsigned_callback=_allow_unsigned, link_id=link_id)


def rejected_count(conn) -> int:
    """Packets refused so far for a missing or bad signature."""
    return conn.mav.signing.reject_count
