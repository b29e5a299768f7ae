# Status of one UAV, published by its proxy at status_rate_hz.
uint8 IDLE=0
uint8 TAKING_OFF=1
uint8 EN_ROUTE=2
uint8 COLLECTING=3
uint8 RETURNING=4
uint8 LANDED=5
uint8 FAILED=6
uint8 LOST=7
std_msgs/Header header         # stamp: the vehicle's time of this status (sim time under use_sim_time); frame "map"
string uav_id                  # UAV of the scenario
uint32 plan_id                 # the plan the vehicle flies
uint8 state                    # one of the constants above
geometry_msgs/Pose pose        # local ENU (m); z above home
float64 latitude               # WGS84 (deg); 0 when unknown
float64 longitude              # WGS84 (deg); 0 when unknown
float64 battery_s              # endurance left (s)
float32 battery_pct            # 0..100
int32 current_waypoint         # index into the route's waypoints, -1 when none
uint32[] sensors_collected     # cumulative: every sensor this UAV has read in the mission
uint32[] sensors_missed        # cumulative: sensors whose upload failed
string[] missed_reasons        # one per sensors_missed entry
string detail                  # free text: why FAILED/LOST, what the vehicle does
Auth auth                      # authentication tag (empty: unsigned)
