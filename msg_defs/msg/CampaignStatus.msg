# A campaign of sorties (planner, fleet/campaign, latched). Times are seconds since the first launch.
std_msgs/Header header         # stamp: the planner's clock (sim time under use_sim_time)
uint32 sortie                  # the sortie under way, or the next one when none flies
bool flying                    # sortie is under way
uint32 plan_id                 # the first plan of the sortie under way, or of the last one flown
float64 launch_s               # when sortie took off (flying) or takes off (the next launch; inf past the horizon)
float64 bytes_collected        # delivered to the UAVs so far
float64 bytes_lost             # lost to buffer overflow so far
uint32 overflow_events         # times a buffer started to overflow, so far
uint32 sensors_dead            # sensors whose battery is empty (dead from the start included)
uint32 age_violations          # times a sensor's data grew older than its max_age_s, so far
uint32 sensors_stale           # sensors whose data is older than their max_age_s now
bool finished                  # no sortie flies and the next would launch past the horizon
