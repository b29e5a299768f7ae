# The route of one UAV: take off at start, visit the waypoints in order, land at the dock.
std_msgs/Header header
string uav_id
uint32 plan_id
geometry_msgs/Point start
geometry_msgs/Point dock
float64 dock_latitude
float64 dock_longitude
RouteWaypoint[] waypoints
float64 planned_duration_s
float64 planned_distance_m
