# Outcome of one sensor upload.
std_msgs/Header header         # stamp: end of the upload (sim time under use_sim_time)
string uav_id                  # UAV that read the sensor
uint32 sensor_id               # SensorNode.id
bool ok                        # true: the data arrived
uint32 data_bytes              # bytes uploaded (0 when not ok)
float64 upload_s               # duration of the upload (s)
string reason                  # why not ok; empty when ok
Auth auth                      # authentication tag (empty: unsigned)
