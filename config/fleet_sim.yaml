# Parameters of sim_clock, the coordinator and four simulated UAV proxies on the default scenario.
# Start each proxy in its namespace, e.g.
#   ros2 run uav_fleet_planner uav_proxy --ros-args -r __ns:=/uav_2 --params-file <share>/config/fleet_sim.yaml
# Node keys start with /** so they also match a fleet moved into a namespace (-r __ns:=/fleetA,
# proxies in /fleetA/uav_N). rcl applies the entries of the params files and -p in the order their
# node keys first appear, and a -p override belongs to the /** entry: /** comes LAST here, so that
# -p NAME:=VALUE after --params-file beats this file. To override a key of one node, use
# -p NODE:NAME:=VALUE (e.g. -p sim_clock:time_scale:=20.0).
/**/sim_clock:
  ros__parameters: {time_scale: 120.0, rate_hz: 50.0}
/**/coordinator:
  ros__parameters:
    use_sim_time: true
    status_timeout_s: 3.0
    battery_margin_s: 30.0
    check_rate_hz: 5.0
/**/uav_1/uav_proxy:
  ros__parameters: {use_sim_time: true, uav_id: uav_1, backend: sim, status_rate_hz: 10.0}
/**/uav_2/uav_proxy:
  ros__parameters: {use_sim_time: true, uav_id: uav_2, backend: sim, status_rate_hz: 10.0, fail_at_s: 1200.0}
/**/uav_3/uav_proxy:
  ros__parameters: {use_sim_time: true, uav_id: uav_3, backend: sim, status_rate_hz: 10.0}
/**/uav_4/uav_proxy:
  ros__parameters: {use_sim_time: true, uav_id: uav_4, backend: sim, status_rate_hz: 10.0}
/**:
  ros__parameters:
    scenario_file: ""
