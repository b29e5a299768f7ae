# Table 1 of the paper for one UAV.
string uav_id
float64 operation_cost
float64 operation_duration_s
float64 time_difference_s      # T_max - T_U (eq. 13)
uint32 visited_sensors
float64 travelled_distance_m
float64 time_violation_s
float64 collected_priority
