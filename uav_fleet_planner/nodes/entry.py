"""Console entry points of the node executables: a signal ends even the start-up with exit code 0.

An installed node executable starts with SIGINT and SIGTERM blocked: its shebang (written by
``setup.py``) runs the interpreter through ``env --block-signal``, and a blocked signal stays
pending, also where its action is "ignore" (a bash script's background job ``planner &``).
:func:`guarded` turns both into KeyboardInterrupt and then unblocks them, so a signal received at
any moment since exec, interpreter start-up included, is delivered to that handler and the
process exits 0. This happens before the node module is imported (rclpy, numpy and, for the
planner, scikit-learn and numba take seconds on a loaded machine), and before any thread or
child process exists, so none inherits the blocked signals; :func:`.lifecycle.run_node` takes
over from there. Started otherwise (``python -m``, pip's ``bin/`` scripts), nothing is blocked
and a signal in the first ~0.1 s still ends the process the default way.
"""

from __future__ import annotations

import importlib
import signal
from collections.abc import Callable
from functools import partial

SIGNALS = {signal.SIGINT, signal.SIGTERM}

#: Signals received since start-up; :func:`.lifecycle.run_node` stops on them too, so a
#: KeyboardInterrupt that a library swallowed or turned into another error still stops the node.
received: list[int] = []


def interrupt(signum: int, frame: object) -> None:
    """Record the signal and raise KeyboardInterrupt (Python's default does so for SIGINT only)."""
    received.append(signum)
    raise KeyboardInterrupt


def guarded(main: Callable[[], int]) -> int:
    """``main()`` with SIGINT and SIGTERM raising KeyboardInterrupt from the first instant; a signal
    pending since exec is delivered as they are unblocked. Returns 0 when a signal ended it."""
    try:
        for sig in SIGNALS:
            signal.signal(sig, interrupt)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
        return main()
    except BaseException:  # e.g. rclpy reports an interrupted import of its C extension as ImportError
        if received:
            return 0
        raise


def _run(module: str) -> int:
    return guarded(lambda: importlib.import_module(f"{__package__}.{module}").main())


#: One entry point per node executable (``setup.py`` console_scripts).
planner = partial(_run, "planner")
uav_proxy = partial(_run, "uav_proxy")
coordinator = partial(_run, "coordinator")
sim_clock = partial(_run, "sim_clock")
recorder = partial(_run, "recorder")
web_view = partial(_run, "web_view")
