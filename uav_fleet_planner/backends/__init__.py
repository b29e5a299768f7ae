"""Vehicle backends of the UAV proxy: a kinematic simulator and a MAVLink bridge (ROS-free)."""
