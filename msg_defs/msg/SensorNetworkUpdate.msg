# A sensor added to or died in the network; the planner re-plans on it.
uint8 ADDED=0
uint8 DIED=1
std_msgs/Header header         # stamp: when the change was seen
uint8 event                    # ADDED or DIED
SensorNode sensor              # for DIED only sensor.id is read
Auth auth                      # authentication tag (empty: unsigned)
