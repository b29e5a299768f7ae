# A UAV wakes a sensor before the upload.
std_msgs/Header header
string uav_id
uint32 sensor_id
uint32 cp_id
