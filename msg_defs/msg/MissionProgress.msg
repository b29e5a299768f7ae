# The coordinator's view of the mission.
std_msgs/Header header
uint32 plan_id
uint32 total
uint32 pending
uint32 assigned
uint32 collected
uint32 abandoned
string[] active_uavs
string[] dropped_uavs
SensorState[] sensors
bool finished
