"""Console entry points of the node executables: a signal ends even the start-up with exit code 0.

A node module imports rclpy, numpy and (the planner) scikit-learn and numba, which take seconds
on a loaded machine. Each entry point here turns SIGINT and SIGTERM into KeyboardInterrupt
before it imports its node module, so a Ctrl-C during those imports exits 0 rather than with a
traceback; :func:`.interfaces.run_node` takes over from there. A signal that arrives before
Python reaches this module (interpreter start-up, the first fraction of a second) still ends
the process the default way.
"""

from __future__ import annotations

import importlib
import signal
from functools import partial


#: Signals received since start-up; :func:`.interfaces.run_node` stops on them too, so a
#: KeyboardInterrupt that a library swallowed or turned into another error still stops the node.
received: list[int] = []


def interrupt(signum: int, frame: object) -> None:
    """Record the signal and raise KeyboardInterrupt (Python's default does so for SIGINT only)."""
    received.append(signum)
    raise KeyboardInterrupt


def _run(module: str) -> int:
    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)
    try:
        main = importlib.import_module(f"{__package__}.{module}").main
    except BaseException:  # e.g. rclpy reports an interrupted import of its C extension as ImportError
        if received:
            return 0
        raise
    return main()


#: One entry point per node executable (``setup.py`` console_scripts).
planner = partial(_run, "planner")
uav_proxy = partial(_run, "uav_proxy")
coordinator = partial(_run, "coordinator")
sim_clock = partial(_run, "sim_clock")
recorder = partial(_run, "recorder")
web_view = partial(_run, "web_view")
