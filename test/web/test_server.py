"""PushServer over real sockets on loopback: the page's files, 404s, bad WebSocket input, slow pages."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import socket
import time

import aiohttp
import pytest

from uav_fleet_planner.web.server import PushServer, WebViewError


@pytest.fixture
def server():
    logs: list[str] = []
    s = PushServer("127.0.0.1", 0, queue_depth=4, warn=logs.append, info=lambda text: None)
    s.start()
    s.logs = logs
    try:
        yield s
    finally:
        s.stop()


async def _get(url: str) -> tuple[int, str]:
    async with aiohttp.ClientSession() as session, session.get(url) as r:
        return r.status, await r.text()


def test_serves_the_page_and_its_files_and_404s_the_rest(server) -> None:
    status, body = asyncio.run(_get(server.url))
    assert status == 200 and "/static/app.js" in body and "http" not in body.replace(server.url, "").split("<body")[0]
    for path in ("static/app.js", "static/style.css"):
        assert asyncio.run(_get(server.url + path))[0] == 200, path
    for path in ("nope", "static/missing.js", "static/../view.py", "ws/extra"):
        assert asyncio.run(_get(server.url + path))[0] == 404, path


def test_a_port_in_use_is_a_one_line_error(server) -> None:
    with pytest.raises(WebViewError, match=rf"^cannot listen on 127.0.0.1:{server.port}: address already in use$"):
        PushServer("127.0.0.1", server.port).start()


async def _next(ws, server: PushServer, delta: str | None, snapshot: str) -> dict:
    """Publish (as the node's timer does, again and again) until a frame arrives; that frame."""
    for _ in range(100):
        server.publish(delta, lambda: snapshot)
        try:
            return json.loads((await ws.receive(timeout=0.1)).data)
        except asyncio.TimeoutError:
            pass
    raise AssertionError("no frame arrived")


async def _talk(server: PushServer) -> list[dict]:
    """Connect, send malformed messages, then a resync; return the frames received."""
    async with aiohttp.ClientSession() as session, session.ws_connect(server.url + "ws") as ws:
        got = [await _next(ws, server, None, json.dumps({"type": "snapshot", "n": 1}))]
        await ws.send_str("{not json")
        await ws.send_bytes(b"\x00\x01")
        await ws.send_str('{"type": "launch"}')
        await ws.send_str('{"type": "resync"}')
        for _ in range(50):
            msg = await _next(ws, server, json.dumps({"type": "delta"}), json.dumps({"type": "snapshot", "n": 2}))
            if msg.get("n") == 2:
                got.append(msg)
                break
    return got


def test_malformed_websocket_messages_are_ignored_with_a_throttled_log_line(server) -> None:
    got = asyncio.run(_talk(server))
    assert [f.get("n") for f in got] == [1, 2], "snapshot on connect, and again after the resync request"
    assert len(server.logs) == 1, server.logs  # three bad messages within the throttle period: one line
    assert "not JSON" in server.logs[0] and "{not json" in server.logs[0]


def _stuck_page(server: PushServer) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads."""
    sock = socket.create_connection(("127.0.0.1", server.port))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                 f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode())
    assert b"101" in sock.recv(1024).split(b"\r\n")[0]
    return sock


async def _last_frame(server: PushServer, n_frames: int, stuck: socket.socket) -> int:
    frame = "x" * 200_000
    async with aiohttp.ClientSession() as session, session.ws_connect(server.url + "ws", max_msg_size=0) as ws:
        for i in range(n_frames):  # the stuck page's queue fills; publish must never wait for it
            server.publish(json.dumps({"i": i, "pad": frame}), lambda i=i: json.dumps({"i": i, "snapshot": True}))
            await asyncio.sleep(0.002)
        last = -1
        for _ in range(200):
            server.publish(None, lambda: json.dumps({"i": n_frames - 1, "snapshot": True}))
            try:
                last = json.loads((await ws.receive(timeout=0.2)).data)["i"]
            except asyncio.TimeoutError:
                continue
            if last == n_frames - 1:
                break
        return last


def test_a_stuck_page_loses_frames_but_neither_blocks_the_publisher_nor_the_other_pages(server) -> None:
    stuck = _stuck_page(server)
    try:
        assert asyncio.run(_last_frame(server, 200, stuck)) == 199, "the live page did not get the latest frame"
        assert server.dropped_frames > 0, "the stuck page's frames should have been dropped and counted"
        left = time.monotonic() + 10.0  # the server notes the live page's close on its own thread
        while server.clients != 1 and time.monotonic() < left:
            time.sleep(0.01)
        assert server.clients == 1, "the stuck page stays connected (the live one has left)"
    finally:
        stuck.close()
