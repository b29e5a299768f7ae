"""ROS-free planning core: scenario, collection points, grouping, DE search, metrics."""
