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

# The C++ typesupports compiled as one translation unit per library (CMake's unity build) rather
# than one per message: the same generated code and symbols, built in about a third less CPU, the
# heavy headers parsed once. The messages' files then declare a dependency's functions again in
# one unit, which -Wredundant-decls would report; the C generator's files share static names, so
# they stay one unit per message.
foreach(typesupport rosidl_typesupport_cpp rosidl_typesupport_fastrtps_cpp rosidl_typesupport_introspection_cpp
    rosidl_typesupport_fastrtps_c)
  if(TARGET ${PROJECT_NAME}__${typesupport})
    set_target_properties(${PROJECT_NAME}__${typesupport} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
    if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      target_compile_options(${PROJECT_NAME}__${typesupport} PRIVATE -Wno-redundant-decls)
    endif()
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
