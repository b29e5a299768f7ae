# A UAV wakes a sensor before the upload.
std_msgs/Header header         # stamp: when the hello was sent (sim time under use_sim_time)
string uav_id                  # UAV sending the hello
uint32 sensor_id               # SensorNode.id woken
uint32 cp_id                   # CollectionPoint.id the UAV hovers at
Auth auth                      # authentication tag (empty: unsigned)
