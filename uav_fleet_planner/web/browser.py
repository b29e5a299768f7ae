"""Finding and starting a headless chromium for the operator page (the browser test, the CPU figure).

Only loopback is used: DevTools listens on 127.0.0.1, and the flags switch off the browser's
own background traffic (updates, sync, metrics).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
INSTALL_HINT = ("install one with `apt-get install chromium` (Debian; `make setup` does it when run as root) or "
                "`snap install chromium` (Ubuntu), or name it in $UAV_BROWSER")


def find_browser() -> str | None:
    """``$UAV_BROWSER``, else the first of :data:`BROWSERS` on PATH, else None."""
    named = os.environ.get("UAV_BROWSER")
    return shutil.which(named) if named else next((p for p in map(shutil.which, BROWSERS) if p), None)


def headless_command(exe: str, profile: Path, url: str = "about:blank", width: int = 1400, height: int = 900,
                     devtools: bool = True) -> list[str]:
    """The command line of a headless chromium on ``url`` with its own ``profile`` folder."""
    cmd = [exe, "--headless=new", "--no-sandbox", "--disable-gpu", f"--user-data-dir={profile}", "--no-first-run",
           "--no-default-browser-check", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-default-apps", "--disable-extensions", "--metrics-recording-only",
           "--mute-audio", f"--window-size={width},{height}"]
    if devtools:  # the port is written to <profile>/DevToolsActivePort
        cmd += ["--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0"]
    return cmd + [url]
