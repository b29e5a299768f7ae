"""A real headless browser for the web view's tests: Debian's chromium, driven over the DevTools protocol.

The DevTools client is a few lines over aiohttp's WebSocket client, on an event loop in its own
thread so tests call it synchronously while they spin their ROS executor. Without a browser the
tests that need one skip, saying why.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import subprocess
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

from uav_fleet_planner.web.browser import BROWSERS, INSTALL_HINT, find_browser, headless_command

NO_BROWSER = f"no chromium found (looked for {', '.join(BROWSERS)}): {INSTALL_HINT}"


class Browser:
    """One headless chromium and one page of it, over the Chrome DevTools Protocol."""

    def __init__(self, exe: str, profile: Path, width: int = 1400, height: int = 900) -> None:
        self.proc = subprocess.Popen(headless_command(exe, profile, width=width, height=height),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.errors: list[str] = []  # uncaught exceptions of the page's scripts
        self._ids = itertools.count(1)
        self._pending: dict[int, asyncio.Future] = {}
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._thread.start()
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not (port_file.is_file() and port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise RuntimeError(f"chromium did not start (exit code {self.proc.poll()})")
            time.sleep(0.05)
        self.port = int(port_file.read_text().split()[0])
        self._run(self._attach())
        self.call("Runtime.enable")
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)

    def _run(self, coro, timeout: float = 30.0):
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout)

    async def _attach(self) -> None:
        import aiohttp

        self._session = aiohttp.ClientSession()
        for _ in range(100):
            async with self._session.get(f"http://127.0.0.1:{self.port}/json/list") as r:
                pages = [t for t in await r.json(content_type=None) if t["type"] == "page"]
            if pages:
                break
            await asyncio.sleep(0.1)
        self._ws = await self._session.ws_connect(pages[0]["webSocketDebuggerUrl"], max_msg_size=0)
        self._reader = asyncio.ensure_future(self._read())

    async def _read(self) -> None:
        async for msg in self._ws:
            data = json.loads(msg.data)
            if "id" in data and data["id"] in self._pending:
                self._pending.pop(data["id"]).set_result(data)
            elif data.get("method") == "Runtime.exceptionThrown":
                self.errors.append(data["params"]["exceptionDetails"].get("exception", {}).get("description", "?"))

    async def _call(self, method: str, params: dict) -> dict:
        i = next(self._ids)
        self._pending[i] = self._loop.create_future()
        await self._ws.send_str(json.dumps({"id": i, "method": method, "params": params}))
        reply = await self._pending[i]
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply["result"]

    def call(self, method: str, **params) -> dict:
        """One DevTools command; its result."""
        return self._run(self._call(method, params))

    def open(self, url: str) -> None:
        """Navigate to ``url`` and wait for its load event."""
        self.call("Page.navigate", url=url)
        deadline = time.monotonic() + 20
        while self.js("document.readyState") != "complete" or self.js("location.href") != url:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{url} did not load")
            time.sleep(0.05)

    def js(self, expression: str):
        """The value of a JavaScript expression in the page."""
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails'].get('text')}")
        return result["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        """Save the page as a PNG."""
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"]))
        return path

    def close(self) -> None:
        async def _close() -> None:
            if getattr(self, "_session", None) is not None:
                await self._session.close()
        if self._thread.is_alive():
            try:
                self._run(_close(), timeout=5)
            finally:
                self._loop.call_soon_threadsafe(self._loop.stop)
                self._thread.join(timeout=5)
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[Browser]:
    """A headless chromium with one page; skips (printing why) where none is installed."""
    exe = find_browser()
    if exe is None:
        print(f"SKIP: {NO_BROWSER}")
        pytest.skip(NO_BROWSER)
    b = Browser(exe, tmp_path / "chromium-profile")
    try:
        yield b
    finally:
        b.close()
