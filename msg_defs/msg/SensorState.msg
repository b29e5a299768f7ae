# Where one sensor stands in the mission.
uint8 PENDING=0
uint8 ASSIGNED=1
uint8 COLLECTED=2
uint8 ABANDONED=3
uint32 sensor_id               # SensorNode.id
uint8 state                    # PENDING, ASSIGNED, COLLECTED or ABANDONED
string uav_id                  # assigned to / collected by; empty otherwise
string reason                  # for ABANDONED: why; otherwise a note or empty
float64 read_s                 # for COLLECTED: when it was read (the coordinator's clock), else -1
float64 data_bytes             # for COLLECTED: bytes the UAV reported uploading; -1 before its report
