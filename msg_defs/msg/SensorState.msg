# Where one sensor stands in the mission.
uint8 PENDING=0
uint8 ASSIGNED=1
uint8 COLLECTED=2
uint8 ABANDONED=3
uint32 sensor_id
uint8 state
string uav_id                  # assigned to / collected by
string reason                  # for ABANDONED
