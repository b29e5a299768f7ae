"""Loader for the Team Orienteering benchmark of Chao, Golden & Wasil (1996).

A file ``pS.M.L.txt`` holds ``n N``, ``m M``, ``tmax T`` and then N lines ``x y score``; the
first node is the start, the last the end. It maps onto :class:`Problem` with the N - 2
customers as visit nodes, M vehicles flying start -> end at unit speed with budget ``tmax``,
no service and no fixed time, so travel time equals the float Euclidean distance.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.problem import Problem

#: The benchmark shipped with the package (``--top-dir`` default; its README names the source).
DEFAULT_TOP_DIR = Path(__file__).resolve().parent / "data" / "top"


class TopFormatError(ValueError):
    """A TOP file that does not follow the format; the message names the file and line."""


@dataclass(frozen=True)
class TopInstance:
    """One benchmark instance with its best-known score (``None`` when not listed)."""

    name: str
    set_id: int
    problem: Problem
    best_known: float | None


def read_top(path: str | Path) -> Problem:
    """Parse one TOP file into a :class:`Problem` named after the file (without ``.txt``)."""
    path = Path(path)
    name = path.name.removesuffix(".txt")
    lines = path.read_text().splitlines()

    def fail(lineno: int, msg: str) -> TopFormatError:
        return TopFormatError(f"{path}:{lineno}: {msg}")

    def header(lineno: int, key: str) -> float:
        if lineno > len(lines):
            raise fail(lineno, f"missing '{key} <value>' header")
        parts = lines[lineno - 1].split()
        if len(parts) != 2 or parts[0] != key:
            raise fail(lineno, f"expected '{key} <value>', got {lines[lineno - 1]!r}")
        try:
            return float(parts[1])
        except ValueError:
            raise fail(lineno, f"'{key}' value {parts[1]!r} is not a number") from None

    n_total, m, tmax = header(1, "n"), header(2, "m"), header(3, "tmax")
    if n_total != int(n_total) or n_total < 2:
        raise fail(1, f"node count {n_total:g} must be an integer >= 2")
    if m != int(m) or m < 1:
        raise fail(2, f"vehicle count {m:g} must be an integer >= 1")
    rows = []
    for lineno in range(4, 4 + int(n_total)):
        if lineno > len(lines):
            raise fail(lineno, f"expected {int(n_total)} node lines, file ends after {lineno - 4}")
        parts = lines[lineno - 1].split()
        try:
            if len(parts) != 3:
                raise ValueError
            rows.append([float(v) for v in parts])
        except ValueError:
            raise fail(lineno, f"expected 'x y score', got {lines[lineno - 1]!r}") from None
    if any(line.strip() for line in lines[3 + int(n_total):]):
        raise fail(4 + int(n_total), f"unexpected text after the {int(n_total)} node lines")
    data = np.array(rows)
    q = int(m)
    return Problem(
        xy=data[1:-1, :2],
        prize=data[1:-1, 2],
        service=np.zeros(len(data) - 2),
        start_xy=np.tile(data[0, :2], (q, 1)),
        end_xy=data[-1, :2],
        speed=1.0,
        budget=tmax,
        name=name,
    )


def read_best_known(path: str | Path) -> dict[str, float]:
    """``instance -> best_known_score`` from ``best_known.csv``."""
    with open(path, newline="") as f:
        return {row["instance"]: float(row["best_known_score"]) for row in csv.DictReader(f)}


def set_of(name: str) -> int:
    """The set number S of an instance named ``pS.M.L``."""
    return int(name.split(".")[0].removeprefix("p"))


def load_top(
    top_dir: str | Path,
    names: list[str] | None = None,
    sample: int | None = None,
    sets: list[int] | None = None,
) -> list[TopInstance]:
    """Load the named instances, or ``sample`` of them spread evenly over ``sets``.

    Sampling is deterministic: within each set the instances are sorted by (M, tmax letter)
    and picked at evenly spaced positions, so small and large budgets are both covered.
    Without ``names`` or ``sample`` every instance of ``sets`` (default: all) is loaded.
    """
    top_dir = Path(top_dir)
    inst_dir = top_dir / "instances"
    if not inst_dir.is_dir():
        raise FileNotFoundError(
            f"TOP benchmark not found: {inst_dir} does not exist (pass --top-dir DIR, the folder "
            "holding instances/ and best_known.csv)"
        )
    bks = read_best_known(top_dir / "best_known.csv")
    if names:
        paths = [inst_dir / f"{name}.txt" for name in names]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            raise FileNotFoundError(f"TOP instance(s) not found: {', '.join(missing)}")
    else:
        by_set: dict[int, list[Path]] = {}
        for p in sorted(inst_dir.glob("p*.txt"), key=_sort_key):
            s = set_of(p.name)
            if sets is None or s in sets:
                by_set.setdefault(s, []).append(p)
        paths = [p for group in by_set.values() for p in group]
        if sample is not None:
            paths = _spread(by_set, sample)
    out = []
    for p in paths:
        problem = read_top(p)
        out.append(TopInstance(problem.name, set_of(p.name), problem, bks.get(problem.name)))
    return out


def _sort_key(p: Path) -> tuple[int, int, int, str]:
    s, m, letter = p.name.removesuffix(".txt").split(".")
    return int(s.removeprefix("p")), int(m), len(letter), letter


def _spread(by_set: dict[int, list[Path]], sample: int) -> list[Path]:
    """``sample`` paths split as evenly as possible over the sets, evenly spaced in each."""
    sets = sorted(by_set)
    out: list[Path] = []
    for i, s in enumerate(sets):
        k = min(len(by_set[s]), sample // len(sets) + (i < sample % len(sets)))
        if k:
            idx = np.linspace(0, len(by_set[s]) - 1, k + 2)[1:-1] if k < len(by_set[s]) else None
            picks = by_set[s] if idx is None else [by_set[s][int(round(j))] for j in idx]
            out.extend(picks)
    return out
