# One stop of a route: hover at a collection point and read its sensors.
uint32 cp_id
geometry_msgs/Point position   # local ENU (m); z is the flight altitude
float64 latitude
float64 longitude
float64 altitude               # above home (m)
uint32[] sensor_ids
float64 arrival_s              # planned, seconds from mission start
float64 departure_s
