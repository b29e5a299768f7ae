# Status of one UAV, published by its proxy.
uint8 IDLE=0
uint8 TAKING_OFF=1
uint8 EN_ROUTE=2
uint8 COLLECTING=3
uint8 RETURNING=4
uint8 LANDED=5
uint8 FAILED=6
uint8 LOST=7
std_msgs/Header header
string uav_id
uint32 plan_id
uint8 state
geometry_msgs/Pose pose        # local ENU (m)
float64 latitude
float64 longitude
float64 battery_s              # endurance left (s)
float32 battery_pct            # 0..100
int32 current_waypoint         # index into the route's waypoints, -1 when none
uint32[] sensors_collected     # cumulative
uint32[] sensors_missed
string[] missed_reasons        # one per sensors_missed entry
string detail
