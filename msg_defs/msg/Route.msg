# The route of one UAV: take off at start, visit the waypoints in order, land at the dock.
std_msgs/Header header         # stamp: when the plan was published; frame "map"
string uav_id                  # UAV of the scenario (its namespace)
uint32 plan_id                 # FleetPlan.plan_id this route belongs to
geometry_msgs/Point start      # take-off position, local ENU (m); the UAV's position for a re-plan
geometry_msgs/Point dock       # landing position, local ENU (m)
float64 dock_latitude          # WGS84 (deg)
float64 dock_longitude         # WGS84 (deg)
RouteWaypoint[] waypoints      # the collection points in flying order; empty = fly to the dock (or stay, if dropped)
float64 planned_duration_s     # take-off to landing T_U (s)
float64 planned_distance_m     # horizontal length start -> waypoints -> dock (m)
