"""A warning for a node on simulated time that hears no ``/clock``: its stamps would all read 0."""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

WAIT_S = 5.0


class ClockWatch:
    """With ``use_sim_time`` on, checks ``wait_s`` (wall) after start that a ``/clock`` message
    has set the node's time, and logs one warning when none has (:attr:`warned`)."""

    def __init__(self, node: Node, wait_s: float = WAIT_S) -> None:
        self.node = node
        self.wait_s = wait_s
        self.warned = False
        self._timer = None
        if node.get_parameter("use_sim_time").value:
            self._timer = node.create_timer(wait_s, self._check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _check(self) -> None:
        self.node.destroy_timer(self._timer)
        if self.node.get_clock().now().nanoseconds == 0:
            self.warned = True
            self.node.get_logger().warning(
                f"use_sim_time is true but no /clock message arrived within {self.wait_s:g} s: time stamps read "
                "0 until one does (start sim_clock, or set use_sim_time:=false)")
