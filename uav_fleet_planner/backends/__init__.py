"""Vehicle backends of the UAV proxy (ROS-free): a kinematic simulator and a MAVLink bridge behind
one protocol (:mod:`.base`), built from the proxy's options (:mod:`.factory`) and driven by the
session (:mod:`.session`)."""
