"""The coordinator's local re-plan, made when the planner is silent: the collaborative mode
(survivors with battery to spare take the sensors the others leave), the plan's own algorithm
and seed, a wall-clock budget. The search's compiled kernels are loaded beforehand in a thread
of their own (:class:`KernelLoader`), so that the budget is not spent on them."""

from __future__ import annotations

import threading
import time

from ..pipeline import PlannerSettings
from ..plan import Plan
from ..replan import FleetState, replan
from ..scenario import Scenario
from ..search import warm_up
from ..search.settings import Mode, SearchSettings


class KernelLoader:
    """The search's compiled kernels (:func:`..search.warm_up`, about 0.5 s from numba's
    cache), loaded once per process in a thread of their own: a node's start is not slowed,
    nor its executor blocked."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Start loading them (once)."""
        with self._lock:
            if self._thread is None:
                self._thread = threading.Thread(target=warm_up, name="search-warm-up", daemon=True)
                self._thread.start()

    def wait(self) -> float:
        """Until they are loaded (started now if need be); the seconds waited."""
        self.start()
        started = time.monotonic()
        assert self._thread is not None
        self._thread.join()
        return time.monotonic() - started


#: The one loader of the process.
KERNELS = KernelLoader()


def local_replan(scenario: Scenario, previous: Plan, state: FleetState, time_limit_s: float) -> Plan:
    """The next plan after ``previous`` for ``state``, collaborative, with ``previous``'s
    algorithm and seed and ``time_limit_s`` of search (wait for :data:`KERNELS` first); raises
    ValueError when none can be made."""
    settings = PlannerSettings(SearchSettings(algorithm=previous.algorithm, mode=Mode.COLLABORATIVE,
                                              seed=previous.seed, time_limit=time_limit_s))
    return replan(scenario, previous, state, settings)
