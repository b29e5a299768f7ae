"""The search's names and parameters: :class:`Mode`, :class:`Algorithm` and :class:`SearchSettings`.

Every other place (the pipeline, the nodes, the CLI, the bench) takes its choices and defaults
from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class Mode(StrEnum):
    """How the UAVs share the sensor network (section 4)."""

    COLLABORATIVE = "collaborative"  # groups are only the starting assignment
    NON_COLLABORATIVE = "non_collaborative"  # UAV k only visits SN-group k


class Algorithm(StrEnum):
    """Which search plans the routes."""

    MEMETIC = "memetic"  # the project's planner: DE with local search and ILS
    PAPER = "paper"  # section 3 / Algorithm 1 as published


def _choice(kind: type[StrEnum], field: str, value: object) -> StrEnum:
    try:
        return kind(value)
    except ValueError:
        raise ValueError(f"{field}: {value!r} is not one of {', '.join(kind)}") from None


@dataclass(frozen=True)
class SearchSettings:
    """Parameters of :func:`~uav_fleet_planner.core.search.solve`, checked when built.

    ``generations`` is the DE's ``t_max`` (``None``: no generation cap, the run ends on
    ``time_limit`` or the caller's stopping criterion). ``time_limit`` is wall-clock seconds:
    of the search in :func:`solve`, of the whole pipeline in ``plan_mission`` and ``replan``.
    Same seed and a run ended by generations: same routes.

    Raises
    ------
    ValueError
        Naming the field, when a value is out of range or not one of the choices.
    """

    algorithm: Algorithm = Algorithm.MEMETIC
    mode: Mode = Mode.COLLABORATIVE
    population: int = 20  # i_max
    generations: int | None = 200  # t_max
    f_m: float = 0.5  # mutation scaling factor F_M (eq. 9)
    f_c: float = 0.9  # crossover factor F_c (eq. 10)
    seed: int = 0
    time_limit: float | None = None  # seconds of wall time, None = no limit

    def __post_init__(self) -> None:
        object.__setattr__(self, "algorithm", _choice(Algorithm, "algorithm", self.algorithm))
        object.__setattr__(self, "mode", _choice(Mode, "mode", self.mode))
        if isinstance(self.population, bool) or not isinstance(self.population, int) or self.population < 4:
            raise ValueError(f"population: must be an integer >= 4, got {self.population!r}")
        if self.generations is not None and (isinstance(self.generations, bool) or not isinstance(
                self.generations, int) or self.generations < 0):
            raise ValueError(f"generations: must be an integer >= 0, got {self.generations!r}")
        if self.generations is None and self.algorithm is Algorithm.PAPER:
            raise ValueError("generations: the paper's algorithm needs a generation count (t_max)")
        if not (isinstance(self.f_m, (int, float)) and 0.0 < self.f_m <= 2.0):
            raise ValueError(f"f_m: must be in (0, 2], got {self.f_m!r}")
        if not (isinstance(self.f_c, (int, float)) and 0.0 <= self.f_c <= 1.0):
            raise ValueError(f"f_c: must be in [0, 1], got {self.f_c!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise ValueError(f"seed: must be an integer in [0, 2^63), got {self.seed!r}")
        if self.time_limit is not None and not (isinstance(self.time_limit, (int, float))
                                                and math.isfinite(self.time_limit) and self.time_limit > 0):
            raise ValueError(f"time_limit: must be a finite number of seconds > 0, got {self.time_limit!r}")
