"""Print what the web view costs the graph: web_view's CPU time over a `make demo` run (4 UAVs).

Starts the installed ``web_view`` as its own process, a headless chromium showing its page (unless
``--no-browser``), then the demo (``python -m uav_fleet_planner.demo --no-web``) until it finishes, and
prints web_view's CPU time (user + system, from /proc) over the demo's wall time.
Run it on loopback: ``scripts/loopback.sh python scripts/web_view_cpu.py``.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from uav_fleet_planner.web.browser import INSTALL_HINT, find_browser, headless_command

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
TICKS = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--time-scale", type=float, default=120.0)
    p.add_argument("--no-browser", action="store_true", help="measure with no page connected")
    args = p.parse_args()
    web = subprocess.Popen([str(LIB / "web_view"), "--ros-args", "-p", "port:=0"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    url_seen, page_seen = threading.Event(), threading.Event()

    def follow() -> None:
        for line in web.stdout:
            lines.append(line)
            if "operator page at" in line:
                url_seen.set()
            if "page connected" in line:
                page_seen.set()

    threading.Thread(target=follow, daemon=True).start()
    browser = None
    try:
        if not url_seen.wait(60):
            print("web_view did not start:\n" + "".join(lines), file=sys.stderr)
            return 1
        url = re.search(r"(http://\S+)", "".join(lines)).group(1)
        if not args.no_browser:
            exe = find_browser()
            if exe is None:
                print(f"no browser: {INSTALL_HINT}; or pass --no-browser", file=sys.stderr)
                return 1
            browser = subprocess.Popen(headless_command(exe, Path(tempfile.mkdtemp()), url, devtools=False),
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if not page_seen.wait(60):
                print("the browser never connected", file=sys.stderr)
                return 1
        cpu0, t0 = cpu_s(web.pid), time.monotonic()
        demo = subprocess.run([sys.executable, "-m", "uav_fleet_planner.demo", "--time-scale", str(args.time_scale),
                               "--out-dir", str(ROOT / "out" / "web_view_cpu"), "--no-web", "--no-record"], capture_output=True, text=True)
        wall, cpu = time.monotonic() - t0, cpu_s(web.pid) - cpu0
        if demo.returncode != 0:
            print(f"the demo failed ({demo.returncode}):\n{demo.stdout[-2000:]}{demo.stderr[-2000:]}", file=sys.stderr)
            return 1
    finally:
        for proc in (browser, web):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT if proc is web else signal.SIGTERM)
                proc.wait(timeout=15)
    summary = next((line for line in demo.stdout.splitlines() if line.startswith("mission ")), "")
    print(f"demo: {summary}")
    print(f"web_view: {cpu:.2f} s CPU over {wall:.1f} s wall = {100 * cpu / wall:.1f} % of one core "
          f"(4 UAVs at 20 Hz status, time scale {args.time_scale:g}, "
          f"{'no page' if args.no_browser else 'one headless chromium page'} connected)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
