"""Where a plan's time goes: wall-clock seconds per named stage, summed over repeats.

A time-limited plan says in its note how much of the limit each stage used
(:meth:`Stages.summary`); the bench and the profile of a short limit read the same figures.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Iterator


class Stages:
    """Ordered stage name -> seconds; a stage timed twice adds up."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def time(self, name: str) -> Iterator[None]:
        """Add the wall time of the ``with`` body to stage ``name``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - t0)

    def add(self, name: str, seconds: float) -> None:
        """Add ``seconds`` to stage ``name``."""
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds

    def summary(self, limit: float | None = None) -> str:
        """``"stage 0.12 s, ..."``, prefixed by ``"of the 1.00 s limit: "`` with a ``limit``."""
        text = ", ".join(f"{name} {s:.3f} s" for name, s in self.seconds.items())
        return text if limit is None else f"of the {limit:.2f} s limit: {text}"
