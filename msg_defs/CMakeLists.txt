cmake_minimum_required(VERSION 3.8)
project(uav_fleet_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Auth.msg"
  "msg/SensorNode.msg"
  "msg/CollectionPoint.msg"
  "msg/SensorNetwork.msg"
  "msg/SensorNetworkUpdate.msg"
  "msg/RouteWaypoint.msg"
  "msg/Route.msg"
  "msg/UavMetrics.msg"
  "msg/FleetPlan.msg"
  "msg/UavStatus.msg"
  "msg/SensorHello.msg"
  "msg/SensorData.msg"
  "msg/SensorState.msg"
  "msg/MissionProgress.msg"
  "msg/CampaignStatus.msg"
  "srv/Replan.srv"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
