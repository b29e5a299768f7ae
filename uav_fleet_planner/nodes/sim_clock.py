"""sim_clock node: publishes /clock running ``time_scale`` times faster than the wall clock.

Nodes started with ``use_sim_time:=true`` then live on simulated time, so a one-hour
mission flies in well under a minute of wall time.
"""

from __future__ import annotations

import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from . import interfaces as itf

CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class SimClockNode(Node):
    """Publishes /clock at ``rate_hz`` (wall), advancing ``time_scale`` simulated s per wall s."""

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_clock", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("time_scale", 100.0, d(description="Simulated seconds per wall second"))
        self.declare_parameter("rate_hz", 50.0, d(description="Wall-clock rate of /clock messages"))
        self.declare_parameter("start_s", 0.0, d(description="Simulated time of the first message (s)"))
        self.time_scale = float(self.get_parameter("time_scale").value)
        if self.time_scale <= 0:
            raise ValueError(f"time_scale must be > 0, got {self.time_scale}")
        self.sim_s = float(self.get_parameter("start_s").value)
        self._wall = time.monotonic()
        self.pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / float(self.get_parameter("rate_hz").value), self.tick, clock=steady)
        self.tick()

    def tick(self) -> None:
        wall = time.monotonic()
        self.sim_s += (wall - self._wall) * self.time_scale
        self._wall = wall
        msg = ClockMsg()
        msg.clock.sec = int(self.sim_s)
        msg.clock.nanosec = int((self.sim_s - int(self.sim_s)) * 1e9)
        self.pub.publish(msg)


def main(args=None) -> int:
    return itf.run_node(SimClockNode, "sim_clock", (ValueError,), args)


if __name__ == "__main__":
    sys.exit(main())
