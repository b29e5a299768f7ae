# One stop of a route: hover at a collection point and read its sensors.
uint32 cp_id                   # CollectionPoint.id
geometry_msgs/Point position   # local ENU (m); z is the flight altitude
float64 latitude               # WGS84 (deg)
float64 longitude              # WGS84 (deg)
float64 altitude               # above home (m)
uint32[] sensor_ids            # sensors read while hovering here
float64 arrival_s              # planned arrival, seconds from mission start (s)
float64 departure_s            # planned departure (s); departure_s - arrival_s = hover time
