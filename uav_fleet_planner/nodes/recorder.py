"""recorder node: writes the mission to a rosbag2 folder (MCAP storage), like ``ros2 bag record -s mcap``.

Records the fleet topics (plan, network, markers, progress, sensor updates) and, for every UAV
of the scenario, its route, path, status, pose, battery, sensor hellos and uploads, stamped
with the node's clock (simulated time under ``use_sim_time``). Latched topics are recorded with
TRANSIENT_LOCAL, so a late recorder still gets the current plan, and ``ros2 bag play`` offers
them latched again. The bag is closed, with its ``metadata.yaml``, when the node is destroyed.
A recorder started again while ``bag_path`` exists (respawned by its launch file, or resuming)
records the rest of the mission to the first free ``<bag_path>_<n>`` beside it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from sensor_msgs.msg import BatteryState
from visualization_msgs.msg import MarkerArray

from uav_fleet_msgs.msg import (FleetPlan, MissionProgress, Route, SensorData, SensorHello, SensorNetwork,
                                SensorNetworkUpdate, UavStatus)

from ..core.default_scenario import load_default_scenario
from ..core.errors import ConfigError
from ..core.scenario import ScenarioError, load_scenario
from ..recording.bag import BagWriter, free_bag_path, typestore
from . import interfaces as itf
from .parameters import Param, declare
from .sim_time import ClockWatch

#: (topic, type, QoS) of the fleet; per UAV, (name under its namespace, type, QoS): the publishers'.
FLEET_TOPICS = ((itf.FLEET_PLAN, FleetPlan, itf.LATCHED), (itf.FLEET_NETWORK, SensorNetwork, itf.LATCHED),
                (itf.FLEET_MARKERS, MarkerArray, itf.LATCHED), (itf.FLEET_PROGRESS, MissionProgress, itf.LATCHED),
                (itf.FLEET_SENSOR_UPDATES, SensorNetworkUpdate, itf.SENSOR_UPDATES))
UAV_TOPICS = (("route", Route, itf.LATCHED), ("path", PathMsg, itf.LATCHED), ("status", UavStatus, itf.STREAM),
              ("pose", PoseStamped, itf.STREAM), ("battery", BatteryState, itf.STREAM),
              ("sensor_hello", SensorHello, itf.STREAM), ("sensor_data", SensorData, itf.STREAM))


def type_name(msg_type: type) -> str:
    """``pkg/msg/Name`` of a generated message class."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def msg_folder() -> Path | None:
    """The installed ``.msg`` files of uav_fleet_msgs."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory("uav_fleet_msgs")) / "msg"
    except PackageNotFoundError:
        return None


class RecorderNode(Node):
    """Subscribes to every mission topic (serialised) and appends each message to the bag."""

    PARAMETERS = (
        Param("bag_path", "", "rosbag2 folder to create (required; when it exists: <bag_path>_<n>)"),
        Param("scenario_file", "", "Scenario YAML whose UAVs are recorded; empty = the built-in default"),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        declare(self, self.PARAMETERS)
        given = self.get_parameter("bag_path").value
        if not given:
            raise ConfigError("parameter bag_path is required")
        bag_path = str(free_bag_path(given))
        if bag_path != given:
            self.get_logger().info(f"{given} exists (an earlier run of this mission): recording to {bag_path}")
        path = self.get_parameter("scenario_file").value
        scenario = load_scenario(path) if path else load_default_scenario()
        self.bag = BagWriter(bag_path, typestore(msg_folder()))
        topics = [*FLEET_TOPICS, *((itf.uav_topic(u.id, n), t, profile) for u in scenario.uavs
                                   for n, t, profile in UAV_TOPICS)]
        for topic, msg_type, profile in topics:
            name = self.resolve_topic_name(topic)
            self.bag.add_topic(name, type_name(msg_type), profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                               profile.depth)
            self.create_subscription(msg_type, topic, lambda raw, name=name: self.on_message(name, raw),
                                     profile, raw=True)
        self.clock_watch = ClockWatch(self)
        self._heard: set[str] = set()  # topics with a message in the bag
        self.get_logger().info(f"recording {len(topics)} topics to {bag_path} (rosbag2, MCAP)")

    def on_message(self, topic: str, raw: bytes) -> None:
        self.bag.write(topic, self.get_clock().now().nanoseconds, raw)
        if topic not in self._heard:  # as `ros2 bag record` says what it records, once per topic
            self._heard.add(topic)
            self.get_logger().info(f"first message on {topic}")

    def destroy_node(self) -> None:
        self.bag.close()
        super().destroy_node()


def main(args=None) -> int:
    from .lifecycle import run_node

    return run_node(RecorderNode, "recorder", (ScenarioError, OSError), args)


if __name__ == "__main__":
    sys.exit(main())
