"""The simulated fleet: sim_clock, planner, coordinator, one sim uav_proxy per UAV (and a recorder).

ros2 launch uav_fleet_planner fleet_sim.launch.py count:=2 time_scale:=60.0 fail:=uav_2:1200 record:=out/bag
(the operator page at http://127.0.0.1:8080/; web_port:=PORT to move it, no_web:=true for none)
Same nodes and arguments as `ros2 run uav_fleet_planner fleet` (uav_fleet_planner.fleet.description).
"""

from uav_fleet_planner.fleet.ros_launch import fleet_launch_description


def generate_launch_description():
    return fleet_launch_description(sitl=False)
