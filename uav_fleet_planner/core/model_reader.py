"""Strict reading of parsed YAML/JSON into typed models (attrs classes and dataclasses), with
cattrs: one error, one line, naming the field path (``sensors[3].x: not a finite number (nan)``).

Numbers, integers, booleans and strings are taken as they are, never converted (``"12"`` is not
a number, ``1`` is not ``true``); a mapping may hold only its model's fields, and a null value
counts as absent (the field's default, or "required field is missing"). Sequences are read as
``tuple[X, ...]`` up to a per-item-type limit, stopping at the first bad item.

A model's own check raises ``ValueError("field: why")`` (the core's convention); a value of the
wrong kind raises :class:`Invalid` (``"why"``): :func:`joined` puts either under its path.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Mapping

import attrs
import cattrs
from cattrs.errors import AttributeValidationNote, IterableValidationError, IterableValidationNote
from cattrs.gen import make_dict_structure_fn

from .checks import kind

Hook = Callable[[Any, type], Any]


class Invalid(ValueError):
    """A value of the wrong kind; its message (``expected a number, got str '12'``) names no field."""


def joined(path: str, exc: BaseException) -> str:
    """``path: why`` for an :class:`Invalid` or a missing key, else ``path.field: why`` (a
    model's ``ValueError("field: why")``); the top level is ``<top level>``."""
    if isinstance(exc, KeyError):
        return f"{path or '<top level>'}: required field is missing"
    if isinstance(exc, Invalid) or not isinstance(exc, ValueError):
        return f"{path or '<top level>'}: {exc}"
    return f"{path}.{exc}" if path else str(exc)


def first_error(exc: BaseException) -> str:
    """The first error cattrs collected in ``exc``, under the field path its notes name."""
    path = ""
    while isinstance(exc, BaseExceptionGroup) and exc.exceptions:
        exc = exc.exceptions[0]
        for note in getattr(exc, "__notes__", ()):
            if isinstance(note, AttributeValidationNote):
                path = f"{path}.{note.name}" if path else note.name
            elif isinstance(note, IterableValidationNote):
                path = f"{path}[{note.index}]"
    return joined(path, exc)


def _number(v: Any, _: type) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise Invalid(f"expected a number, got {kind(v)}")
    if not math.isfinite(v):
        raise Invalid(f"not a finite number ({v})")
    return float(v)


def _integer(v: Any, _: type) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise Invalid(f"expected an integer, got {kind(v)}")
    return int(v)


def _boolean(v: Any, _: type) -> bool:
    if not isinstance(v, bool):
        raise Invalid(f"expected true or false, got {kind(v)}")
    return v


def _string(v: Any, _: type) -> str:
    if not isinstance(v, str) or not v:
        raise Invalid(f"expected a non-empty string, got {kind(v)}")
    return v


def _is_sequence(t: Any) -> bool:
    """``tuple[X, ...]``."""
    return getattr(t, "__origin__", None) is tuple and len(t.__args__) == 2 and t.__args__[1] is Ellipsis


class ModelReader:
    """Reads mappings into ``models`` (attrs classes or dataclasses) with the rules of the module
    docstring; ``hooks`` read other types, ``limits`` cap the length of a list per item type."""

    def __init__(self, models: tuple[type, ...], hooks: Mapping[type, Hook] | None = None,
                 limits: Mapping[type, int] | None = None):
        self.models, self.limits = frozenset(models), dict(limits or {})
        self.converter = cattrs.Converter(detailed_validation=True)
        for cls, hook in {float: _number, int: _integer, bool: _boolean, str: _string, **(hooks or {})}.items():
            self.converter.register_structure_hook(cls, hook)
        self.converter.register_structure_hook_func(_is_sequence, self._items)
        self.converter.register_structure_hook_factory(lambda t: t in self.models, self._mapping_hook)

    def read(self, data: Any, cls: type) -> Any:
        """``data`` as a ``cls``; ``ValueError("field.path: why")`` for the first bad field."""
        try:
            return self.converter.structure(data, cls)
        except (ValueError, KeyError, TypeError, cattrs.BaseValidationError) as exc:
            raise ValueError(first_error(exc)) from None

    def _items(self, v: Any, t: Any) -> tuple:
        if not isinstance(v, list):
            raise Invalid(f"expected a list, got {kind(v)}")
        item = t.__args__[0]
        limit = self.limits.get(item)
        if limit is not None and len(v) > limit:
            raise Invalid(f"{len(v)} {item.__name__.lower()}s, more than the limit of {limit}")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(self.converter.structure(x, item))
            except Exception as exc:
                exc.add_note(IterableValidationNote(f"Structuring {t} @ index {i}", i, item))
                raise IterableValidationError(f"While structuring {t}", [exc], t) from None
        return tuple(out)

    def _mapping_hook(self, cls: type) -> Hook:
        build = make_dict_structure_fn(cls, self.converter)
        names = [f.name for f in (attrs.fields(cls) if attrs.has(cls) else dataclasses.fields(cls))]
        known = set(names)

        def hook(v: Any, _: type) -> Any:
            if not isinstance(v, dict):
                raise Invalid(f"expected a mapping, got {kind(v)}")
            for key in v:
                if key not in known:
                    raise ValueError(f"{str(key)[:60]}: unknown field (expected one of: {', '.join(names)})")
            return build({k: x for k, x in v.items() if x is not None}, cls)

        return hook
