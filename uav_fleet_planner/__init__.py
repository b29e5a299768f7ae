"""uav_fleet_planner: multi-UAV data collection over a wireless sensor network.

``uav_fleet_planner.core`` is the ROS-free planning core; ``uav_fleet_planner.nodes``
holds the thin rclpy nodes that translate messages to and from it.
"""

__version__ = "0.1.0"
