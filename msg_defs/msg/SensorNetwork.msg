# The sensor network as the planner sees it.
std_msgs/Header header         # frame_id: the scenario's local ENU frame ("map")
string scenario_name           # Scenario.name
float64 origin_latitude        # geodetic origin of the local ENU frame, WGS84 (deg)
float64 origin_longitude       # WGS84 (deg)
float64 origin_altitude        # above the WGS84 ellipsoid (m)
float64 link_range_m           # line-of-sight link range of a sensor (m): a collection point is within it of each of its sensors
SensorNode[] sensors           # every sensor of the scenario
CollectionPoint[] collection_points   # the collection points the plan's stops hover at
