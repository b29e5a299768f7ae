"""``/diagnostics`` for every node: one DiagnosticStatus per node and per UAV link.

The ROS convention (``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``): each status has
a ``name`` (the node's fully qualified name, or ``<node>: <uav_id> link``), a level OK / WARN /
ERROR and a one-line message; ``values`` carry the figures behind it. Published once a second
of wall time, and at once when a level changes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Header

if TYPE_CHECKING:
    from ..core.mission.monitor import Health

DIAGNOSTICS = "/diagnostics"
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
#: The levels of the core's health objects (``ok``, ``warn``, ``error``) as DiagnosticStatus levels.
LEVELS = {"ok": OK, "warn": WARN, "error": ERROR}


class Diagnostics:
    """The statuses one node reports; :meth:`set` updates one, a timer publishes them all."""

    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self.node = node
        self.name = node.get_fully_qualified_name()
        self._statuses: dict[str, DiagnosticStatus] = {}
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def set(self, level: bytes, message: str, link: str = "", part: str = "", **values: object) -> None:
        """Set the node's status (``link`` and ``part`` empty), that of the link to UAV ``link``,
        or that of a ``part`` of the node (e.g. ``authentication``)."""
        name = f"{self.name}: {link} link" if link else f"{self.name}: {part}" if part else self.name
        before = self._statuses.get(name)
        self._statuses[name] = DiagnosticStatus(
            level=level, name=name, message=message, hardware_id=link,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        if before is not None and before.level != level:
            self.publish()

    def report(self, health: Health) -> None:
        """Set the node's status (the ledger's counts as its values) and each UAV link's from the
        mission monitor's :class:`~..core.mission.monitor.Health`."""
        self.set(LEVELS[health.level], health.message, **health.counts)
        for link in health.links:
            self.set(LEVELS[link.level], link.message, link=link.uav_id, **link.values)

    def level(self, link: str = "") -> bytes | None:
        """The level last set for the node (or a link), None if never set."""
        status = self._statuses.get(f"{self.name}: {link} link" if link else self.name)
        return status.level if status else None

    def publish(self) -> None:
        """Publish every status set so far."""
        if self._statuses:
            self._pub.publish(DiagnosticArray(header=Header(stamp=self.node.get_clock().now().to_msg()),
                                              status=list(self._statuses.values())))
