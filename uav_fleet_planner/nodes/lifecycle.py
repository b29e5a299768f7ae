"""The process lifecycle of every node executable: ``--help``, init, spin until a signal, bounded clean-up.

:func:`run_node` is the ``main`` of each node module. A SIGINT or SIGTERM ends the process with
exit code 0, also when a callback or the clean-up is stuck (:data:`STOP_TIMEOUT_S`,
:data:`CLEANUP_TIMEOUT_S`); a clean-up stuck inside a C call that holds the interpreter lock ends
after :data:`LOCKED_CLEANUP_TIMEOUT_S` with every thread's stack and exit code 1. A configuration
error gives one FATAL line and exit code 2.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import socket
import sys
import threading

from ..core.errors import ConfigError
from .entry import interrupt, received
from .parameters import usage


def events_executor():
    """rclpy's EventsExecutor (C++ dispatch: a fraction of the per-message cost), where this rclpy has it."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        from rclpy.executors import SingleThreadedExecutor as EventsExecutor
    return EventsExecutor()


def run_node(node_class, name: str, config_errors: tuple[type[BaseException], ...] = (), args=None,
             make_executor=None) -> int:
    """The ``main`` of every node: ``--help``, init, construct, spin until Ctrl-C, clean up.

    ``-h``/``--help`` before ``--ros-args`` prints the usage (``node_class.PARAMETERS``, then its
    ``STATE_PARAMETERS`` when it keeps a mission store) and returns 0 without starting anything.
    A configuration error (ConfigError, a refused parameter, or one of ``config_errors``) is
    logged as one FATAL line and gives exit code 2.
    SIGINT and SIGTERM, also during start-up, exit 0: once the node runs they only set a flag
    that the spin loop checks between callbacks, so shutdown never cuts into a callback. A
    clean-up stuck for ``CLEANUP_TIMEOUT_S`` ends the process anyway, with the same exit code; one
    stuck with the interpreter lock held (no Python thread runs) ends after ``LOCKED_CLEANUP_TIMEOUT_S``.
    ``make_executor`` makes the executor (default: a SingleThreadedExecutor).
    """
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "-h" in own or "--help" in own:
        summary = (sys.modules[node_class.__module__].__doc__ or "").strip().split("\n\n")[0]
        print(usage(name, summary, getattr(node_class, "PARAMETERS", ()),
                    getattr(node_class, "STATE_PARAMETERS", ())))
        return 0
    stop = received  # signals since start-up, also those a library swallowed during imports
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    node, executor, watch, code = None, None, None, 0
    for sig in previous:  # during start-up (rcl_init, a first plan may take seconds) both interrupt it
        signal.signal(sig, interrupt)
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        node = node_class()
        for sig in previous:
            signal.signal(sig, lambda signum, frame: stop.append(signum))
        watch = _StopWatch(name)
        executor = (make_executor or SingleThreadedExecutor)()
        executor.add_node(node)
        while not stop:
            executor.spin_once(timeout_sec=0.1)
    except (ConfigError, ParameterException, *config_errors) as e:
        rclpy.logging.get_logger(name).fatal(f"{name}: {e}")
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if not stop:
            raise
        # else: a signal surfaced as another error inside a library call: it is a Ctrl-C too
    finally:
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)  # a second Ctrl-C must not cut the clean-up short
        watchdog = threading.Timer(CLEANUP_TIMEOUT_S, _cleanup_overdue, (name, code))
        watchdog.daemon = True
        watchdog.start()
        locked_watch = _arm_locked_watch()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        watchdog.cancel()
        if locked_watch:
            faulthandler.cancel_dump_traceback_later()
        if watch is not None:
            watch.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


#: Wall seconds the clean-up after a stop may take before the process exits anyway.
CLEANUP_TIMEOUT_S = 5.0


#: Wall seconds the clean-up may take inside a C call that holds the interpreter lock (where the
#: CLEANUP_TIMEOUT_S watchdog, a Python thread, cannot run) before faulthandler's own thread prints
#: every thread's stack and exits with code 1.
LOCKED_CLEANUP_TIMEOUT_S = CLEANUP_TIMEOUT_S + 2.0


#: Wall seconds from a SIGINT/SIGTERM to the process's end, whatever its main thread is doing.
STOP_TIMEOUT_S = 8.0


class _StopWatch:
    """Ends the process STOP_TIMEOUT_S after its first SIGINT/SIGTERM, with exit code 0 and one
    line, even when the main thread never gets back to the spin loop (a callback stuck in C code
    defers Python's signal handler; CPython's C handler still writes the signal to the wakeup fd,
    which a thread of this watch reads)."""

    def __init__(self, name: str) -> None:
        self._read, self._write = socket.socketpair()
        self._write.setblocking(False)
        self._closed = threading.Event()
        self._previous = signal.set_wakeup_fd(self._write.fileno(), warn_on_full_buffer=False)
        threading.Thread(target=self._watch, args=(name,), name="stop-watch", daemon=True).start()

    def _watch(self, name: str) -> None:
        try:
            while (data := self._read.recv(16)) and not {signal.SIGINT, signal.SIGTERM} & set(data):
                pass
        except OSError:  # closed: the node ended
            return
        if data and not self._closed.wait(STOP_TIMEOUT_S):
            sys.stderr.write(f"[{name}] still running {STOP_TIMEOUT_S:g} s after the stop signal; exiting\n")
            sys.stderr.flush()
            os._exit(0)

    def close(self) -> None:
        """The node ended in time: stop watching."""
        self._closed.set()
        signal.set_wakeup_fd(self._previous)
        self._read.shutdown(socket.SHUT_RDWR)  # wakes the watch thread, which returns
        self._write.close()


def _arm_locked_watch() -> bool:
    """Arm faulthandler's watch (a C thread, needs no interpreter lock) for the clean-up; False
    where the process has no standard error to write the stacks to."""
    try:
        faulthandler.dump_traceback_later(LOCKED_CLEANUP_TIMEOUT_S, exit=True, file=sys.__stderr__)
    except (AttributeError, ValueError, OSError):
        return False
    return True


def _cleanup_overdue(name: str, code: int) -> None:
    """A clean-up stuck past CLEANUP_TIMEOUT_S (seen rarely in DDS teardown on a loaded machine):
    say so and exit with the code the node would have had; the node's state is already on disk
    (every change is committed before it is published)."""
    sys.stderr.write(f"[{name}] clean-up took over {CLEANUP_TIMEOUT_S:g} s; exiting without waiting for it\n")
    sys.stderr.flush()
    os._exit(code)
