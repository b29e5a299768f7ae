"""A warning for a node on simulated time that hears no ``/clock``: its stamps would all read 0."""

from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..core.clock_silence import ClockSilence

WAIT_S = 5.0
#: Wall seconds between two checks; a check delayed longer was blocked, not spinning.
PERIOD_S = 0.25


class ClockWatch:
    """With ``use_sim_time`` on, logs one warning (:attr:`warned`) once the node has spun for
    ``wait_s`` wall seconds without a ``/clock`` message setting its time (:class:`ClockSilence`):
    time spent in a long start-up or callback, while clock messages queue up, does not count."""

    def __init__(self, node: Node, wait_s: float = WAIT_S) -> None:
        self.node = node
        self.wait_s = wait_s
        self.warned = False
        self._timer = None
        if node.get_parameter("use_sim_time").value:
            self._silence = ClockSilence(wait_s, min(PERIOD_S, wait_s))
            self._timer = node.create_timer(self._silence.period_s, self._check,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _check(self) -> None:
        heard = self.node.get_clock().now().nanoseconds != 0
        if self._silence.tick(time.monotonic(), heard):
            self.warned = True
            self.node.get_logger().warning(
                f"use_sim_time is true but no /clock message arrived within {self.wait_s:g} s: time stamps read "
                "0 until one does (start sim_clock, or set use_sim_time:=false)")
        if self._silence.over:
            self.node.destroy_timer(self._timer)
            self._timer = None
