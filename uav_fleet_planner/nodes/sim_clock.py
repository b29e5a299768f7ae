"""sim_clock node: publishes /clock running ``time_scale`` times faster than the wall clock.

Nodes started with ``use_sim_time:=true`` then live on simulated time, so a one-hour
mission flies in well under a minute of wall time. Each time is committed to the mission store
before it is published; a restarted sim_clock continues from the last one (time never runs
backwards).
"""

from __future__ import annotations

import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from ..mission_store import StoreError
from . import interfaces as itf
from .diagnostics import OK, Diagnostics
from .parameters import Param, declare
from .state import STATE_PARAMETERS, open_node_store

CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class SimClockNode(Node):
    """Publishes /clock at ``rate_hz`` (wall), advancing ``time_scale`` simulated s per wall s."""

    STATE_PARAMETERS = STATE_PARAMETERS  # declared by open_node_store (--help lists them)
    PARAMETERS = (
        Param("time_scale", 100.0, "Simulated seconds per wall second (applied live)", 0.001, 100_000.0,
              read_only=False),
        Param("rate_hz", 50.0, "Wall-clock rate of /clock messages", 0.1, 1000.0),
        Param("start_s", 0.0, "Simulated time of the first message (s)", 0.0, 1.0e9),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_clock", **kwargs)
        declare(self, self.PARAMETERS)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.time_scale = float(self.get_parameter("time_scale").value)
        self.store = open_node_store(self)
        self.sim_s = max(float(self.get_parameter("start_s").value), float(self.store.get("sim_s", 0.0)))
        self._wall = time.monotonic()
        self.diagnostics = Diagnostics(self)
        self.pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(self.get_parameter("rate_hz").value), self.tick, clock=steady)
        self.tick()

    def _apply_parameters(self, changed: list) -> None:
        """A new ``time_scale`` applies from now on: the time flown so far keeps the old one."""
        for p in changed:
            if p.name == "time_scale":
                self.tick()
                self.time_scale = float(p.value)

    def tick(self) -> None:
        wall = time.monotonic()
        self.sim_s += (wall - self._wall) * self.time_scale
        self._wall = wall
        self.store.put("sim_s", self.sim_s)
        self.diagnostics.set(OK, f"simulated time {self.sim_s:.1f} s at {self.time_scale:g}x", sim_s=round(self.sim_s, 3))
        msg = ClockMsg()
        msg.clock.sec = int(self.sim_s)
        msg.clock.nanosec = int((self.sim_s - int(self.sim_s)) * 1e9)
        self.pub.publish(msg)


def main(args=None) -> int:
    from .lifecycle import run_node

    return run_node(SimClockNode, "sim_clock", (StoreError,), args)


if __name__ == "__main__":
    sys.exit(main())
