"""recorder node: writes the mission to a rosbag2 folder (MCAP storage), like ``ros2 bag record -s mcap``.

Records the fleet topics (plan, network, markers, progress, sensor updates) and, for every UAV
of the scenario, its route, path, status, pose, battery, sensor hellos and uploads, stamped
with the node's clock (simulated time under ``use_sim_time``). Latched topics are recorded with
TRANSIENT_LOCAL, so a late recorder still gets the current plan, and ``ros2 bag play`` offers
them latched again. The bag is closed, with its ``metadata.yaml``, when the node is destroyed.
"""

from __future__ import annotations

import sys
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import BatteryState
from visualization_msgs.msg import MarkerArray

from uav_fleet_msgs.msg import (FleetPlan, MissionProgress, Route, SensorData, SensorHello, SensorNetwork,
                                SensorNetworkUpdate, UavStatus)

from ..core.default_scenario import load_default_scenario
from ..core.scenario import ScenarioError, load_scenario
from ..recording.bag import BagWriter, typestore
from . import interfaces as itf

#: (topic, type, latched) of the fleet; per UAV, (name under its namespace, type, latched).
FLEET_TOPICS = ((itf.FLEET_PLAN, FleetPlan, True), (itf.FLEET_NETWORK, SensorNetwork, True),
                (itf.FLEET_MARKERS, MarkerArray, True), (itf.FLEET_PROGRESS, MissionProgress, True),
                (itf.FLEET_SENSOR_UPDATES, SensorNetworkUpdate, False))
UAV_TOPICS = (("route", Route, True), ("path", PathMsg, True), ("status", UavStatus, False),
              ("pose", PoseStamped, False), ("battery", BatteryState, False),
              ("sensor_hello", SensorHello, False), ("sensor_data", SensorData, False))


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

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("bag_path", "", d(description="rosbag2 folder to create (must not exist)",
                                                 read_only=True))
        self.declare_parameter("scenario_file", "", d(description="Scenario YAML whose UAVs are recorded; "
                                                                  "empty = built-in default", read_only=True))
        bag_path = self.get_parameter("bag_path").value
        if not bag_path:
            raise ValueError("parameter bag_path is required")
        path = self.get_parameter("scenario_file").value
        scenario = load_scenario(path) if path else load_default_scenario()
        self.bag = BagWriter(bag_path, typestore(msg_folder()))
        topics = [*FLEET_TOPICS, *((itf.uav_topic(u.id, n), t, latched) for u in scenario.uavs
                                   for n, t, latched in UAV_TOPICS)]
        for topic, msg_type, latched in topics:
            profile = itf.LATCHED if latched else itf.STREAM
            name = self.resolve_topic_name(topic)
            self.bag.add_topic(name, type_name(msg_type), latched, profile.depth)
            self.create_subscription(msg_type, topic, lambda raw, name=name: self.on_message(name, raw),
                                     profile, raw=True)
        self.get_logger().info(f"recording {len(topics)} topics to {bag_path} (rosbag2, MCAP)")

    def on_message(self, topic: str, raw: bytes) -> None:
        self.bag.write(topic, self.get_clock().now().nanoseconds, raw)

    def destroy_node(self) -> None:
        self.bag.close()
        super().destroy_node()


def main(args=None) -> int:
    return itf.run_node(RecorderNode, "recorder", (ScenarioError, ValueError, OSError), args)


if __name__ == "__main__":
    sys.exit(main())
