# The plan of the whole fleet.
std_msgs/Header header
uint32 plan_id
string scenario_name
string mode                    # collaborative | non_collaborative
string algorithm               # memetic | paper
uint32 seed
Route[] routes
uint32[] abandoned_sensor_ids
string[] abandoned_reasons     # one per abandoned_sensor_ids entry
UavMetrics[] metrics
float64 collected_priority
float64 collected_priority_share   # 0..1 of the alive sensors' total priority
