# Parameters of the coordinator and four simulated UAV proxies on the default scenario.
# Start each proxy in its namespace, e.g.
#   ros2 run uav_fleet_planner uav_proxy --ros-args -r __ns:=/uav_2 --params-file config/fleet_sim.yaml
/**:
  ros__parameters:
    use_sim_time: true
    scenario_file: ""
/coordinator:
  ros__parameters:
    status_timeout_s: 3.0
    battery_margin_s: 30.0
    check_rate_hz: 5.0
/uav_1/uav_proxy:
  ros__parameters: {uav_id: uav_1, backend: sim, status_rate_hz: 10.0}
/uav_2/uav_proxy:
  ros__parameters: {uav_id: uav_2, backend: sim, status_rate_hz: 10.0, fail_at_s: 1200.0}
/uav_3/uav_proxy:
  ros__parameters: {uav_id: uav_3, backend: sim, status_rate_hz: 10.0}
/uav_4/uav_proxy:
  ros__parameters: {uav_id: uav_4, backend: sim, status_rate_hz: 10.0}
/sim_clock:
  ros__parameters: {time_scale: 120.0, rate_hz: 50.0, use_sim_time: false}
