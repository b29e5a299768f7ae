"""Authentication tags: a genuine message passes once; missing, wrong, stale, replayed ones do not."""

from __future__ import annotations

import os
import stat

import pytest

from uav_fleet_planner.core.auth import (
    AuthError, FleetKey, KeyRing, Signer, Tag, Verifier, generate_key_file, load_keys,
)


class Clock:
    def __init__(self, ns: int = 1_700_000_000 * 10**9) -> None:
        self.ns = ns

    def __call__(self) -> int:
        return self.ns


def ring(key_id: str = "k1", byte: int = 7) -> KeyRing:
    return KeyRing((FleetKey(key_id, bytes([byte]) * 32),))


def signed(signer: Signer, content: bytes) -> tuple[Tag, bytes]:
    """A message ``content`` with its fields: the payload covers them (as the serialized message does)."""
    key_id, sender, ts, counter = signer.fields()
    payload = b"|".join([key_id.encode(), sender.encode(), str(ts).encode(), str(counter).encode(), content])
    return Tag(key_id, sender, ts, counter, signer.tag(payload)), payload


def test_a_genuine_message_passes_once_and_its_replay_is_refused() -> None:
    clock = Clock()
    signer, verifier = Signer(ring(), "/uav_1/uav_proxy", clock), Verifier(ring(), clock=clock)
    tag, payload = signed(signer, b"status")
    assert verifier.check("uav_1/status", tag, payload) is None
    assert verifier.check("uav_1/status", tag, payload).startswith("replayed: counter")
    clock.ns += 10**6
    newer, payload2 = signed(signer, b"status 2")
    assert verifier.check("uav_1/status", newer, payload2) is None
    assert verifier.check("uav_1/sensor_data", tag, payload) is None  # counters are per stream
    assert verifier.accepted == 3 and verifier.refused == {"replayed": 1}
    assert verifier.summary() == "3 accepted, 1 refused (replayed 1)"


def test_missing_wrong_unknown_and_stale_tags_are_refused() -> None:
    clock = Clock()
    verifier = Verifier(ring(), window_s=30.0, clock=clock)
    tag, payload = signed(Signer(ring(), "me", clock), b"x")
    assert verifier.check("s", Tag("", "me", tag.timestamp_ns, tag.counter, b""), payload).startswith("missing")
    assert verifier.check("s", tag, payload + b"!").startswith("wrong")  # content changed
    forged, fp = signed(Signer(ring(byte=8), "me", clock), b"x")  # the right id, another key
    assert verifier.check("s", forged, fp).startswith("wrong")
    other, op = signed(Signer(ring("k2"), "me", clock), b"x")
    assert verifier.check("s", other, op) == "unknown key: key id 'k2'"
    clock.ns += 31 * 10**9
    assert verifier.check("s", tag, payload).startswith("stale: timestamp 31.0 s old")
    clock.ns -= 62 * 10**9
    assert verifier.check("s", tag, payload).startswith("stale: timestamp 31.0 s ahead")
    clock.ns += 31 * 10**9 - 30 * 10**9  # exactly the window: accepted
    assert verifier.check("s", tag, payload) is None
    assert verifier.refused == {"missing": 1, "wrong": 2, "unknown key": 1, "stale": 2}


def test_the_counter_grows_across_a_restart_of_the_sender() -> None:
    clock = Clock()
    first = Signer(ring(), "me", clock)
    counters = [first.fields()[3] for _ in range(1000)]  # a burst: faster than the clock
    again = Signer(ring(), "me", clock)  # restarted in the same microsecond range
    clock.ns += 2 * 10**9
    assert counters == sorted(set(counters)) and again.fields()[3] > counters[-1]


def test_rotation_the_first_key_signs_every_key_verifies(tmp_path) -> None:
    path = tmp_path / "fleet.key"
    path.write_text(f"# rotated\nnew {'ab' * 32}\nold {'cd' * 32}  # dropped next week\n\n")
    keys = load_keys(path)
    assert keys.signing.key_id == "new" and [k.key_id for k in keys.keys] == ["new", "old"]
    clock = Clock()
    old_sender = Signer(KeyRing((FleetKey("old", bytes.fromhex("cd" * 32)),)), "me", clock)
    tag, payload = signed(old_sender, b"x")
    assert Verifier(keys, clock=clock).check("s", tag, payload) is None
    assert "hidden" in repr(keys.signing) and "ab" * 4 not in repr(keys)


@pytest.mark.parametrize("text, why", [
    ("", "no key"), ("k1 abc\n", "line 1: expected '<key id> <64 hex digits>'"),
    (f"k1 {'zz' * 32}\n", "line 1"), (f"k1 {'ab' * 32}\nk1 {'cd' * 32}\n", "key ids repeat"),
    (f"k1 {'ab' * 32} extra\n", "line 1")])
def test_a_key_file_that_cannot_be_used_is_one_line_naming_why(tmp_path, text, why) -> None:
    path = tmp_path / "fleet.key"
    path.write_text(text)
    with pytest.raises(AuthError, match=why) as e:
        load_keys(path)
    assert "ab" * 8 not in str(e.value)
    with pytest.raises(AuthError, match="key file .*missing.key"):
        load_keys(tmp_path / "missing.key")


def test_a_generated_key_file_is_private_and_loads(tmp_path) -> None:
    path = tmp_path / "run" / "fleet.key"
    key = generate_key_file(path, "run1")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert load_keys(path).signing == key and generate_key_file(tmp_path / "b.key").secret != key.secret
