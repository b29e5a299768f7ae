"""The rclpy nodes: thin translators between uav_fleet_msgs and the ROS-free core."""
