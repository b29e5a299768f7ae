# A hover position from which a UAV uploads every sensor in sensor_ids (affinity propagation).
uint32 id
geometry_msgs/Point position   # local ENU (m)
float64 latitude
float64 longitude
uint32[] sensor_ids
float64 hover_s                # hello + upload time of all its sensors (s)
float64 priority               # summed rho of its sensors
