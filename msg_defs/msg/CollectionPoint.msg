# A hover position from which a UAV uploads every sensor in sensor_ids (affinity propagation).
uint32 id                      # collection point id, unique within a plan
geometry_msgs/Point position   # local ENU frame "map" (m); z = 0
float64 latitude               # WGS84 (deg)
float64 longitude              # WGS84 (deg)
uint32[] sensor_ids            # sensors read from here (SensorNode.id)
float64 hover_s                # hello + upload time of all its sensors (s)
float64 priority               # summed collection priority rho of its sensors (1..100 each)
