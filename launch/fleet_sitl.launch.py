"""The SITL fleet: planner, coordinator, one mavlink uav_proxy per UAV (config/fleet_sitl.yaml), wall clock.

ros2 launch uav_fleet_planner fleet_sitl.launch.py uavs:=uav_1,uav_2 record:=out/bag
Same nodes and arguments as `ros2 run uav_fleet_planner fleet --sitl` (uav_fleet_planner.fleet.description).
"""

from uav_fleet_planner.fleet.ros_launch import fleet_launch_description


def generate_launch_description():
    return fleet_launch_description(sitl=True)
