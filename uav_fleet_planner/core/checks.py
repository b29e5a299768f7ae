"""Checks the core's data classes run on construction: each raises ``ValueError("field: why")``."""

from __future__ import annotations

import math
from typing import Any, Iterable


def kind(v: Any) -> str:
    """The type and a short repr of ``v`` (at most about 60 characters) for error messages."""
    if isinstance(v, (dict, list)):
        return type(v).__name__
    text = repr(v)
    return f"{type(v).__name__} {text if len(text) <= 60 else text[:57] + '...'}"


def check_number(name: str, v: Any, low: float | None = None, high: float | None = None,
                 strict_low: bool = False, finite: bool = True) -> None:
    """Raise ``ValueError("name: ...")`` unless ``v`` is a number (finite unless ``finite`` is
    False: NaN then stands for "not reported") within the bounds."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{name}: expected a number, got {kind(v)}")
    if math.isnan(v) and not finite:
        return
    if not math.isfinite(v):
        raise ValueError(f"{name}: not a finite number ({v})")
    if low is not None and (v <= low if strict_low else v < low):
        raise ValueError(f"{name}: must be {'>' if strict_low else '>='} {low:g} (got {v:g})")
    if high is not None and v > high:
        raise ValueError(f"{name}: must be <= {high:g} (got {v:g})")


def check_integer(name: str, v: Any, low: int = 0, high: int | None = None) -> None:
    """Raise ``ValueError("name: ...")`` unless ``v`` is an integer (not a bool) in ``[low, high]``."""
    if isinstance(v, bool) or not isinstance(v, int) or v < low or (high is not None and v > high):
        bounds = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise ValueError(f"{name}: must be an integer {'in ' if high is not None else ''}{bounds}, got {kind(v)}")


def check_type(name: str, v: Any, cls: type | tuple[type, ...]) -> None:
    """Raise ``ValueError("name: expected cls, got ...")`` unless ``v`` is an instance of ``cls``."""
    classes = cls if isinstance(cls, tuple) else (cls,)
    if not isinstance(v, classes) or (isinstance(v, bool) and bool not in classes):
        names = " or ".join(c.__name__ for c in classes)
        raise ValueError(f"{name}: expected {names}, got {kind(v)}")


def check_items(name: str, items: Any, cls: type | tuple[type, ...]) -> None:
    """Raise ``ValueError("name[3]: expected cls, ...")`` unless ``items`` is a list (or tuple)
    whose every item is a ``cls``."""
    check_type(name, items, (list, tuple))
    for i, v in enumerate(items):
        check_type(f"{name}[{i}]", v, cls)


def check_ids(name: str, ids: Any, high: int | None = None) -> None:
    """Raise ``ValueError("name[3]: ...")`` unless ``ids`` is a list (or tuple) of integers in
    ``[0, high]``."""
    check_type(name, ids, (list, tuple))
    for i, v in enumerate(ids):
        check_integer(f"{name}[{i}]", v, 0, high)


def check_unique(name: str, ids: Iterable[Any]) -> None:
    """Raise ``ValueError("name[i].id: duplicate id ...")`` when an id repeats."""
    seen: dict = {}
    for i, v in enumerate(ids):
        if v in seen:
            raise ValueError(f"{name}[{i}].id: duplicate id {v!r} (also {name}[{seen[v]}])")
        seen[v] = i
