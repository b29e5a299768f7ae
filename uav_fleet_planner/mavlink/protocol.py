"""Client side of the MAVLink command and mission (upload) protocols.

Both work on any *link* that offers ``send(msg)``, ``subscribe(types)`` (a context manager
yielding an object with ``get(timeout) -> msg | None``), ``conn`` (the pymavlink connection)
and ``target_system``/``target_component`` — :class:`~.link.MavLink` does.
"""

from __future__ import annotations

import time
from typing import Sequence

from . import mavutil
from .mission import MissionItem, encode_item

mav = mavutil.mavlink

#: Mission protocol defaults (mavlink.io "Mission Protocol", timeouts and retries).
MISSION_TIMEOUT_S = 1.5
MISSION_RETRIES = 5
#: Command protocol defaults: resend COMMAND_LONG with confirmation+1 on timeout.
COMMAND_TIMEOUT_S = 1.0
COMMAND_RETRIES = 3


def enum_name(enum: str, value: int) -> str:
    """``enum_name("MAV_RESULT", 2) == "MAV_RESULT_DENIED"``; unknown values as ``ENUM(v)``."""
    entry = mav.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum}({value})"


class CommandError(RuntimeError):
    """A command was refused (``result`` is its MAV_RESULT) or never acknowledged (``result`` None)."""

    def __init__(self, command: int, result: int | None, detail: str = ""):
        self.command, self.result = command, result
        self.result_name = "no COMMAND_ACK" if result is None else enum_name("MAV_RESULT", result)
        super().__init__(f"{enum_name('MAV_CMD', command)}: {self.result_name}{' (' + detail + ')' if detail else ''}")


class MissionUploadError(RuntimeError):
    """The vehicle NACKed the upload (``result`` is its MAV_MISSION_RESULT) or it timed out (None)."""

    def __init__(self, result: int | None, detail: str = ""):
        self.result = result
        self.result_name = "timeout" if result is None else enum_name("MAV_MISSION_RESULT", result)
        super().__init__(f"mission upload failed: {self.result_name}{' (' + detail + ')' if detail else ''}")


def _from_target(link, msg) -> bool:
    return msg.get_srcSystem() == link.target_system


def send_command(link, command: int, params: Sequence[float] = (), timeout: float = COMMAND_TIMEOUT_S,
                 retries: int = COMMAND_RETRIES):
    """Send COMMAND_LONG and wait for its COMMAND_ACK; raise :class:`CommandError` unless ACCEPTED."""
    p = list(params) + [0.0] * (7 - len(params))
    with link.subscribe({"COMMAND_ACK"}) as sub:
        for confirmation in range(retries + 1):
            link.send(link.conn.mav.command_long_encode(
                link.target_system, link.target_component, command, confirmation, *p))
            deadline = time.monotonic() + timeout
            while (left := deadline - time.monotonic()) > 0:
                ack = sub.get(left)
                if ack is None or ack.command != command or not _from_target(link, ack):
                    continue
                if ack.result == mav.MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + timeout
                    continue
                if ack.result != mav.MAV_RESULT_ACCEPTED:
                    raise CommandError(command, ack.result)
                return ack
    raise CommandError(command, None, f"{retries + 1} tries, {timeout:g} s each")


def set_message_interval(link, msg_id: int, rate_hz: float, **kw) -> None:
    """MAV_CMD_SET_MESSAGE_INTERVAL: stream ``msg_id`` at ``rate_hz`` (0 stops it)."""
    interval_us = -1 if rate_hz <= 0 else 1e6 / rate_hz
    send_command(link, mav.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, interval_us), **kw)


def set_current_item(link, seq: int, **kw) -> None:
    """MAV_CMD_DO_SET_MISSION_CURRENT: make mission item ``seq`` the one being flown."""
    send_command(link, mav.MAV_CMD_DO_SET_MISSION_CURRENT, (seq,), **kw)


def upload_mission(link, items: Sequence[MissionItem], mission_type: int = mav.MAV_MISSION_TYPE_MISSION,
                   timeout: float = MISSION_TIMEOUT_S, retries: int = MISSION_RETRIES) -> int:
    """Upload ``items`` by MISSION_COUNT / MISSION_REQUEST(_INT) / MISSION_ITEM_INT / MISSION_ACK.

    Answers both MISSION_REQUEST_INT and the legacy MISSION_REQUEST with MISSION_ITEM_INT.
    On a timeout it resends MISSION_COUNT (nothing requested yet) or the last item sent, at most
    ``retries`` times in a row. MISSION_ACK INVALID_SEQUENCE (the vehicle got a stale item) is
    not fatal; any other error ACK raises :class:`MissionUploadError`. Returns the resends used.
    """
    n = len(items)
    count_msg = link.conn.mav.mission_count_encode(link.target_system, link.target_component, n, mission_type)
    last_sent = None
    misses = resends = 0
    with link.subscribe({"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}) as sub:
        link.send(count_msg)
        deadline = time.monotonic() + timeout
        while True:
            msg = sub.get(max(0.0, deadline - time.monotonic()))
            if msg is None:
                misses += 1
                if misses > retries:
                    link.send(link.conn.mav.mission_ack_encode(link.target_system, link.target_component,
                                                               mav.MAV_MISSION_OPERATION_CANCELLED, mission_type))
                    raise MissionUploadError(None, f"no answer after {retries} resends of {timeout:g} s")
                link.send(count_msg if last_sent is None else encode_item(
                    link.conn, items[last_sent], link.target_system, link.target_component, mission_type))
                resends += 1
                deadline = time.monotonic() + timeout
                continue
            if not _from_target(link, msg) or getattr(msg, "mission_type", 0) != mission_type:
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type == mav.MAV_MISSION_ACCEPTED:
                    if last_sent == n - 1 or n == 0:
                        return resends
                    continue  # a stale ACK of an earlier transfer
                if msg.type == mav.MAV_MISSION_INVALID_SEQUENCE:
                    continue
                raise MissionUploadError(msg.type)
            if not 0 <= msg.seq < n:
                raise MissionUploadError(mav.MAV_MISSION_INVALID_SEQUENCE, f"vehicle requested item {msg.seq} of {n}")
            if last_sent is None or msg.seq > last_sent:
                misses = 0
            last_sent = msg.seq
            link.send(encode_item(link.conn, items[msg.seq], link.target_system, link.target_component, mission_type))
            deadline = time.monotonic() + timeout


class ParamError(RuntimeError):
    """A parameter could not be read or set."""


def _param_value(link, sub, name: str, timeout: float):
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        msg = sub.get(left)
        if msg is not None and _from_target(link, msg) and msg.param_id == name:
            return msg
    return None


def get_param(link, name: str, timeout: float = COMMAND_TIMEOUT_S, retries: int = COMMAND_RETRIES) -> float:
    """PARAM_REQUEST_READ ``name`` -> its PARAM_VALUE; :class:`ParamError` when none comes."""
    with link.subscribe({"PARAM_VALUE"}) as sub:
        for _ in range(retries + 1):
            link.send(link.conn.mav.param_request_read_encode(
                link.target_system, link.target_component, name.encode(), -1))
            if (msg := _param_value(link, sub, name, timeout)) is not None:
                return float(msg.param_value)
    raise ParamError(f"parameter {name}: no PARAM_VALUE after {retries + 1} requests")


def set_param(link, name: str, value: float, timeout: float = COMMAND_TIMEOUT_S, retries: int = COMMAND_RETRIES,
              param_type: int = mav.MAV_PARAM_TYPE_REAL32) -> None:
    """PARAM_SET ``name`` until the vehicle's PARAM_VALUE echoes ``value``; :class:`ParamError`
    naming the value it kept (a refusal) or that none came."""
    got = None
    with link.subscribe({"PARAM_VALUE"}) as sub:
        for _ in range(retries + 1):
            link.send(link.conn.mav.param_set_encode(
                link.target_system, link.target_component, name.encode(), value, param_type))
            if (msg := _param_value(link, sub, name, timeout)) is not None:
                got = float(msg.param_value)
                if abs(got - value) <= 1e-6 * max(1.0, abs(value)):
                    return
    raise ParamError(f"parameter {name}: set to {value:g}, "
                     + ("no PARAM_VALUE" if got is None else f"the vehicle kept {got:g}"))


class MissionDownloadError(RuntimeError):
    """The mission could not be read back from the vehicle."""

    def __init__(self, detail: str):
        super().__init__(f"mission download failed: {detail}")


def download_mission(link, mission_type: int = mav.MAV_MISSION_TYPE_MISSION, timeout: float = MISSION_TIMEOUT_S,
                     retries: int = MISSION_RETRIES) -> list[MissionItem]:
    """Read the vehicle's mission: MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT per
    item -> MISSION_ITEM_INT, then MISSION_ACK; each request resent on timeout ``retries`` times."""
    conn = link.conn.mav
    ts, tc = link.target_system, link.target_component
    items: list[MissionItem] = []
    with link.subscribe({"MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK"}) as sub:
        count = None
        for _ in range(retries + 1):
            link.send(conn.mission_request_list_encode(ts, tc, mission_type))
            deadline = time.monotonic() + timeout
            while count is None and (left := deadline - time.monotonic()) > 0:
                msg = sub.get(left)
                if msg is not None and _from_target(link, msg) and msg.get_type() == "MISSION_COUNT" \
                        and getattr(msg, "mission_type", 0) == mission_type:
                    count = msg.count
                elif msg is not None and msg.get_type() == "MISSION_ACK" and _from_target(link, msg) \
                        and msg.type != mav.MAV_MISSION_ACCEPTED:
                    raise MissionDownloadError(enum_name("MAV_MISSION_RESULT", msg.type))
            if count is not None:
                break
        if count is None:
            raise MissionDownloadError(f"no MISSION_COUNT after {retries + 1} requests")
        while len(items) < count:
            seq = len(items)
            for _ in range(retries + 1):
                link.send(conn.mission_request_int_encode(ts, tc, seq, mission_type))
                deadline = time.monotonic() + timeout
                got = None
                while got is None and (left := deadline - time.monotonic()) > 0:
                    msg = sub.get(left)
                    if msg is not None and msg.get_type() == "MISSION_ITEM_INT" and _from_target(link, msg) \
                            and msg.seq == seq:
                        got = msg
                if got is not None:
                    items.append(MissionItem(
                        got.seq, got.command, got.frame, got.param1, got.param2, got.param3, got.param4,
                        got.x * 1e-7, got.y * 1e-7, got.z, got.current, got.autocontinue))
                    break
            else:
                raise MissionDownloadError(f"no item {seq} of {count} after {retries + 1} requests")
        link.send(conn.mission_ack_encode(ts, tc, mav.MAV_MISSION_ACCEPTED, mission_type))
    return items
