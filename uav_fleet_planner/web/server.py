"""The operator page's HTTP + WebSocket server (aiohttp), in its own thread and event loop.

``GET /`` serves the page, ``GET /static/<file>`` its script and style (all from the package;
nothing from the internet), ``GET /ws`` is the WebSocket that pushes JSON frames to the page.
Anything else is a 404. The ROS side hands frames over with :meth:`PushServer.publish`, which
never blocks: each page has a bounded queue, and when a slow or vanished page lets its queue
fill, the frame is dropped (counted in :attr:`PushServer.dropped_frames`) and the page gets a
whole snapshot once it catches up. A page may send ``{"type": "resync"}`` to ask for a
snapshot; any other message is ignored with a (throttled) log line.

``POST /action`` (when the server has an :class:`~.actions.ActionDesk`) is an operator action:
the desk checks it, a refusal is answered at once, an action let through goes to ``on_action``
(the node, which calls the UAV's service) and is answered with what it replies. Refused or not,
``on_action`` hears of every one, so that it is logged. The reply is JSON ``{"ok", "message"}``
with the :class:`~.actions.Answer`'s HTTP status.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from pathlib import Path
from typing import Callable

from aiohttp import WSMsgType, web

from ..core.errors import ConfigError
from .actions import ActionDesk, ActionRequest, Answer

STATIC = Path(__file__).resolve().parent / "static"
#: Largest request body (bytes): a bigger action is answered 413 by aiohttp.
ACTION_MAX_BYTES = 4096
#: ``on_action(asked, refusal, reply)``: ``refusal`` None means the action is to be done and
#: ``reply(answer)`` called (from any thread) with its outcome.
OnAction = Callable[[ActionRequest, Answer | None, Callable[[Answer], None] | None], None]


class WebViewError(ConfigError):
    """The server cannot start (address in use, bad host)."""


class Throttle:
    """Calls ``log`` at most once per ``period_s``, telling how many calls it held back."""

    def __init__(self, log: Callable[[str], None], period_s: float = 5.0) -> None:
        self.log, self.period_s = log, period_s
        self._last, self._held = -float("inf"), 0

    def __call__(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last < self.period_s:
            self._held += 1
            return
        more = f" ({self._held} more since the last such line)" if self._held else ""
        self._last, self._held = now, 0
        self.log(text + more)


class _Client:
    """One connected page: its socket, its frame queue, and whether it needs a snapshot."""

    def __init__(self, ws: web.WebSocketResponse, peer: str, depth: int) -> None:
        self.ws, self.peer = ws, peer
        self.queue: asyncio.Queue[str] = asyncio.Queue(maxsize=depth)
        self.needs_snapshot = True
        self.dropped = 0


class PushServer:
    """Serves the page and pushes frames to every connected page; see the module docstring."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, queue_depth: int = 16,
                 warn: Callable[[str], None] = print, info: Callable[[str], None] = print,
                 static_dir: Path = STATIC, desk: ActionDesk | None = None,
                 on_action: OnAction | None = None) -> None:
        if (desk is None) != (on_action is None):
            raise ValueError("actions need both a desk and an on_action callback")
        self.host, self.port, self.queue_depth = host, port, queue_depth
        self.info = info
        self.desk, self.on_action = desk, on_action
        self.static_dir = static_dir
        self.bad_message = Throttle(warn)
        self.dropped_frames = 0
        self._clients: set[_Client] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self._snapshot_wanted = threading.Event()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    @property
    def clients(self) -> int:
        return len(self._clients)

    # -- life cycle ---------------------------------------------------------------------------

    def start(self, timeout_s: float = 10.0) -> None:
        """Bind and serve in a daemon thread; raises :class:`WebViewError` when the address cannot be used."""
        ready = threading.Event()
        failure: list[BaseException] = []
        self._thread = threading.Thread(target=self._serve, args=(ready, failure), name="web_view", daemon=True)
        self._thread.start()
        if not ready.wait(timeout_s):
            raise WebViewError(f"web server did not start on {self.host}:{self.port} within {timeout_s:g} s")
        if failure:
            e = failure[0]
            why = str(getattr(e, "strerror", None) or e).rsplit(": ", 1)[-1]  # asyncio wraps it in the address
            raise WebViewError(f"cannot listen on {self.host}:{self.port}: {why}")

    def stop(self) -> None:
        """Close every page's socket and the server; joins the thread."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None or not thread.is_alive():
            return
        asyncio.run_coroutine_threadsafe(self._shutdown(), loop).result(timeout=5.0)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=5.0)

    def _serve(self, ready: threading.Event, failure: list[BaseException]) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(self._start_site())
            self._loop = loop
        except OSError as e:
            failure.append(e)
        ready.set()
        if failure:
            loop.close()
            return
        loop.run_forever()
        loop.close()

    async def _start_site(self) -> None:
        app = web.Application(client_max_size=ACTION_MAX_BYTES)
        app.router.add_get("/", self._index)
        app.router.add_get("/ws", self._websocket)
        if self.desk is not None:
            app.router.add_post("/action", self._action)
        app.router.add_static("/static/", self.static_dir, show_index=False, follow_symlinks=True)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        try:
            await site.start()
        except OSError:
            await self._runner.cleanup()
            raise
        self.port = int(self._runner.addresses[0][1])  # the port chosen when port=0

    async def _shutdown(self) -> None:
        for client in list(self._clients):
            await client.ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    # -- frames from the ROS side -------------------------------------------------------------

    def publish(self, delta: str | None, snapshot: Callable[[], str]) -> None:
        """Queue ``delta`` (a JSON frame) for every page; pages that need one get ``snapshot()`` instead.

        Called from the ROS thread; never blocks. ``snapshot`` is called (on the caller's thread,
        after the delta was taken) only when some page needs a whole state.
        """
        loop = self._loop
        if loop is None:
            return
        snap = None
        if self._snapshot_wanted.is_set():  # cleared first: a page arriving meanwhile sets it again
            self._snapshot_wanted.clear()
            snap = snapshot()
        if delta is not None or snap is not None:
            loop.call_soon_threadsafe(self._deliver, delta, snap)

    def _deliver(self, delta: str | None, snap: str | None) -> None:
        for client in self._clients:
            if client.needs_snapshot:
                if snap is None:
                    self._snapshot_wanted.set()
                    continue
                frame = snap
            elif delta is None:
                continue
            else:
                frame = delta
            if client.queue.full():  # a slow page: drop, and resync it once it has room again
                client.dropped += 1
                self.dropped_frames += 1
                client.needs_snapshot = True
                self._snapshot_wanted.set()
                continue
            client.queue.put_nowait(frame)
            client.needs_snapshot = False

    # -- handlers -----------------------------------------------------------------------------

    async def _index(self, request: web.Request) -> web.StreamResponse:
        return web.FileResponse(self.static_dir / "index.html", headers={"Cache-Control": "no-cache"})

    async def _action(self, request: web.Request) -> web.StreamResponse:
        raw = await request.read()
        asked, refusal = self.desk.check(raw, request.content_type, request.headers.get("Origin"), request.host,
                                         request.remote or "?")
        if refusal is not None:
            self.on_action(asked, refusal, None)
            return web.json_response(refusal.body(), status=refusal.status)
        loop = asyncio.get_running_loop()
        answered: asyncio.Future[Answer] = loop.create_future()

        def reply(answer: Answer) -> None:
            loop.call_soon_threadsafe(lambda: answered.done() or answered.set_result(answer))

        self.on_action(asked, None, reply)
        answer = await answered
        return web.json_response(answer.body(), status=answer.status)

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=64 * 1024)
        await ws.prepare(request)
        client = _Client(ws, request.remote or "?", self.queue_depth)
        self._clients.add(client)
        self._snapshot_wanted.set()
        self.info(f"page connected from {client.peer} ({len(self._clients)} connected)")
        writer = asyncio.ensure_future(self._write(client))
        try:
            async for msg in ws:
                self._on_message(client, msg)
        finally:
            self._clients.discard(client)
            writer.cancel()
            self.info(f"page from {client.peer} left ({len(self._clients)} connected, "
                      f"{client.dropped} frames dropped for it)")
        return ws

    async def _write(self, client: _Client) -> None:
        try:
            while not client.ws.closed:
                await client.ws.send_str(await client.queue.get())
        except (ConnectionError, RuntimeError):  # the page went away mid-send
            pass

    def _on_message(self, client: _Client, msg) -> None:
        if msg.type != WSMsgType.TEXT:
            if msg.type in (WSMsgType.BINARY, WSMsgType.ERROR):
                self.bad_message(f"web_view: ignored a {msg.type.name.lower()} WebSocket message from {client.peer}")
            return
        try:
            data = json.loads(msg.data)
        except ValueError:
            self.bad_message(f"web_view: ignored a WebSocket message from {client.peer} that is not JSON: "
                             f"{msg.data[:60]!r}")
            return
        if not isinstance(data, dict) or data.get("type") != "resync":
            self.bad_message(f"web_view: ignored a WebSocket message from {client.peer} with no known type "
                             f"(expected {{\"type\": \"resync\"}}): {msg.data[:60]!r}")
            return
        client.needs_snapshot = True
        self._snapshot_wanted.set()
