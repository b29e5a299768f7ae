"""Mission recording: rosbag2 folders (MCAP storage) written and read without ROS (``rosbags``)."""
