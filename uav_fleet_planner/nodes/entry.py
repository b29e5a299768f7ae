"""Console entry points of the node executables: a signal ends even the start-up with exit code 0.

A node module imports rclpy, numpy and (the planner) scikit-learn and numba, which take seconds
on a loaded machine. Each entry point here turns SIGINT and SIGTERM into KeyboardInterrupt
before it imports its node module, so a Ctrl-C during those imports exits 0 rather than with a
traceback; :func:`.interfaces.run_node` takes over from there.
"""

from __future__ import annotations

import importlib
import signal
from functools import partial


def interrupt(signum: int, frame: object) -> None:
    """A signal handler that raises KeyboardInterrupt (Python's default for SIGINT only)."""
    raise KeyboardInterrupt


def _run(module: str) -> int:
    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)
    try:
        main = importlib.import_module(f"{__package__}.{module}").main
    except KeyboardInterrupt:
        return 0
    return main()


#: One entry point per node executable (``setup.py`` console_scripts).
planner = partial(_run, "planner")
uav_proxy = partial(_run, "uav_proxy")
coordinator = partial(_run, "coordinator")
sim_clock = partial(_run, "sim_clock")
recorder = partial(_run, "recorder")
web_view = partial(_run, "web_view")
