# Table 1 of the paper for one UAV, as planned.
string uav_id                  # UAV of the scenario
float64 operation_cost         # Q(U_j) of the search's cost (dimensionless)
float64 operation_duration_s   # T_U: take-off to landing (s)
float64 time_difference_s      # T_diff = T_max - T_U (eq. 13, s), T_max = the routing budget: battery at the plan's start - reserve (endurance - reserve - duration for the first plan); negative = over budget
uint32 visited_sensors         # sensors on its route
float64 travelled_distance_m   # horizontal route length (m)
float64 time_violation_s       # max(0, -time_difference_s) (s)
float64 collected_priority     # summed priority rho of the sensors on its route
