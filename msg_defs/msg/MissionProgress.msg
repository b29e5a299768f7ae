# The coordinator's view of the mission (published latched, and at check_rate_hz).
std_msgs/Header header         # stamp: the coordinator's clock (sim time under use_sim_time)
uint32 plan_id                 # the plan the ledger follows
uint32 total                   # sensors in the ledger
uint32 pending                 # not on any route yet (waiting for a re-plan)
uint32 assigned                # on a UAV's route, not read yet
uint32 collected               # read by a UAV
uint32 abandoned               # given up, each with a reason in sensors[]
string[] active_uavs           # UAVs still taking part
string[] dropped_uavs          # UAVs dropped out (silent, FAILED/LOST or short of battery)
SensorState[] sensors          # every sensor's state, by sensor id
bool finished                  # every UAV landed or dropped; no sensor pending or assigned
