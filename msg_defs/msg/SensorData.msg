# Outcome of one sensor upload.
std_msgs/Header header
string uav_id
uint32 sensor_id
bool ok
uint32 data_bytes
float64 upload_s
string reason                  # why not ok
