# The sensor network as the planner sees it.
std_msgs/Header header         # frame_id: the scenario's local ENU frame ("map")
string scenario_name
float64 origin_latitude        # geodetic origin of the local ENU frame
float64 origin_longitude
float64 origin_altitude
float64 link_range_m
SensorNode[] sensors
CollectionPoint[] collection_points
