"""Campaign settings: one frozen, validated object (horizon, recharge, sensor model, search budget)."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class Method(str, enum.Enum):
    """How each sortie chooses what to read."""

    LOOKAHEAD = "lookahead"  # bytes that waiting would lose, as prizes of the orienteering search
    MYOPIC = "myopic"  # the paper's one-sortie planner on the current priorities
    OVERDUE = "overdue"  # most-overdue-first greedy insertion
    PYVRP = "pyvrp"  # a prize-collecting VRP with time windows solved by PyVRP (the bench extra)


@dataclass(frozen=True)
class CampaignSettings:
    """How a campaign runs; every field is checked on construction (``ValueError`` naming it).

    ``fill_cycles`` sets the default data rate of a sensor without ``data_rate_Bps``: its empty
    buffer fills in ``fill_cycles`` read cycles. ``energy_drain_per_h`` is the default share of a
    full battery a sensor without ``energy_drain_per_h`` of its own uses per hour. A sensor
    without ``max_age_s`` of its own must be read within ``max_age_cycles`` read cycles (by
    default the time its empty buffer takes to fill at the default rate); a longer gap is an age
    violation.
    """

    horizon_s: float = 86_400.0  # the campaign: sorties launched before this time
    recharge_s: float = 1_800.0  # on the ground between landing and the next take-off
    fill_cycles: float = 9.0  # default data rate = buffer_bytes / (fill_cycles * read_cycle_s)
    energy_drain_per_h: float = 0.005  # default residual-energy use per hour (1 = a full battery)
    max_age_cycles: float = 9.0  # default max_age_s = max_age_cycles * read_cycle_s
    lookahead_sorties: int = 3  # sorties the look-ahead values deferral over
    discount: float = 0.5  # weight of each further sortie's loss in the look-ahead prize
    arrival_fraction: float = 0.5  # expected read time into a sortie, as a share of the budget
    population: int = 8  # DE population per sortie
    generations: int = 6  # DE generations per sortie (the search budget; deterministic)
    seed: int = 0  # seed of sortie k is seed + k
    pyvrp_iterations: int = 2_000  # PyVRP iterations per sortie (the pyvrp method's search budget)

    def __post_init__(self) -> None:
        positive = ("horizon_s", "fill_cycles", "max_age_cycles")
        non_negative = ("recharge_s", "energy_drain_per_h")
        unit = ("discount", "arrival_fraction")
        for name in positive + non_negative + unit:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{name}: expected a finite number, got {value!r}")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be > 0 (got {getattr(self, name):g})")
        for name in non_negative:
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0 (got {getattr(self, name):g})")
        for name in unit:
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name}: must be in [0, 1] (got {getattr(self, name):g})")
        for name, low in (("lookahead_sorties", 1), ("population", 4), ("generations", 0), ("seed", 0),
                          ("pyvrp_iterations", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{name}: expected an integer, got {value!r}")
            if value < low:
                raise ValueError(f"{name}: must be >= {low} (got {value})")
