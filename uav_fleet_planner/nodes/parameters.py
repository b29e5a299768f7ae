"""Node parameters the ROS way: one table per node, declared with descriptors, checked on set.

Each node lists its parameters as :class:`Param` rows. :func:`declare` registers the node's
on-set callback first and then declares every row with a descriptor that carries its range
(``FloatingPointRange``/``IntegerRange``), its choices (``additional_constraints``) and
``read_only`` where a change could not be applied. So a value from a params file, a ``-p``
override or a later ``ros2 param set`` passes the same checks, and a refusal names the
parameter and the reason. An integer given for a double parameter (``time_limit_s:=10``) is
taken as that double when the conversion is exact. :func:`usage` is the ``--help`` text.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import ConfigError

#: Largest integer a double holds exactly.
_EXACT_INT = 2**53


@dataclass(frozen=True)
class Param:
    """One declared parameter: default (its type is the parameter's), meaning, range or choices."""

    name: str
    default: bool | int | float | str
    description: str
    low: float | None = None  # inclusive range, for int and float parameters
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = True  # False: the node applies a change while it runs

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor ``ros2 param describe`` shows."""
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.choices:
            d.additional_constraints = f"one of: {', '.join(self.choices)}"
        if self.low is not None and isinstance(self.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(self.low), to_value=float(self.high))]
        elif self.low is not None and isinstance(self.default, int) and not isinstance(self.default, bool):
            d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
        return d

    def problem(self, value: object) -> str | None:
        """Why ``value`` cannot be this parameter's (beyond rclpy's type and range checks), or None."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name}: not a finite number ({value})"
        if self.choices and value not in self.choices:
            return f"{self.name}: {value!r} is not one of {', '.join(self.choices)}"
        return None


def declare(node: Node, params: tuple[Param, ...],
            check: Callable[[dict[str, object]], str | None] | None = None) -> dict[str, object]:
    """Declare ``params`` on ``node`` and keep every later change to them checked.

    ``check`` sees the values after a runtime change (all parameters, the new ones merged in) and
    returns a refusal reason (``"name: why"``) or None. Returns the declared values by name.
    Raises rclpy.exceptions.ParameterException (its message names the parameter) when a given
    value has the wrong type, is out of range, not finite or not one of the choices, and
    ConfigError when ``check`` refuses the declared values.
    """
    by_name = {p.name: p for p in params}

    def on_set(changes: list[Parameter]) -> SetParametersResult:
        for c in changes:
            problem = by_name[c.name].problem(c.value) if c.name in by_name else None
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        if check is not None and all(node.has_parameter(p.name) for p in params):
            values = {p.name: node.get_parameter(p.name).value for p in params}
            values.update({c.name: c.value for c in changes})
            problem = check(values)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    for p in params:
        _declare_one(node, p)
    values = {p.name: node.get_parameter(p.name).value for p in params}
    problem = check(values) if check is not None else None
    if problem:
        raise ConfigError(f"parameter {problem}")
    return values


def _declare_one(node: Node, p: Param) -> None:
    """Declare ``p``, taking a given value (params file, ``-p``) as rclpy does, but an integer given
    for a double as that double when the conversion is exact."""
    try:
        node.declare_parameter(p.name, p.default, p.descriptor())
    except InvalidParameterTypeException:
        given = _given_integer(node, p)
        if given is None:
            raise
        node.declare_parameter(p.name, float(given), p.descriptor(), ignore_override=True)


def _given_integer(node: Node, p: Param) -> int | None:
    """The integer given for double parameter ``p`` when a double holds it exactly, else None; read
    by declaring ``p`` untyped for a moment (rclpy has no public view of the given values)."""
    if not isinstance(p.default, float):
        return None
    value = node.declare_parameter(p.name, p.default, ParameterDescriptor(dynamic_typing=True)).value
    node.undeclare_parameter(p.name)
    exact = isinstance(value, int) and not isinstance(value, bool) and abs(value) <= _EXACT_INT
    return value if exact else None


def usage(executable: str, summary: str, params: tuple[Param, ...], state: tuple[Param, ...] = ()) -> str:
    """The ``--help`` text: how to run the node and every parameter with default and range
    (``state``: the mission-store parameters of a node that keeps state, listed after its own)."""
    lines = [f"usage: {executable} [--ros-args [-r __ns:=/NS] [-p NAME:=VALUE ...] [--params-file FILE]]",
             "", summary, "", "parameters:"]
    for title, rows in (("", params), ("mission state (kept on disk, resumed on restart):", state)):
        if title and rows:
            lines += ["", title]
        for p in rows:
            limits = (f" [{p.low:g}, {p.high:g}]" if p.low is not None else
                      f" {{{', '.join(p.choices)}}}" if p.choices else "")
            live = "" if p.read_only else " (settable at runtime)"
            lines.append(f"  {p.name} ({type(p.default).__name__}, default {p.default!r}){limits}{live}: "
                         f"{p.description}")
    return "\n".join(lines)
