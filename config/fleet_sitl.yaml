# A 2-vehicle ArduCopter SITL fleet on config/scenarios/sitl_copter.yaml (run from the repository
# root, or give scenario_file as an absolute path). docs/sitl.md has the commands, tried here:
#   arducopter -S --model + --speedup 4 -I <i> --sysid <i+1> --home <uav_(i+1) start>,500,0 --defaults copter.parm
# instance i listens on TCP 5760 + 10*i (give that to the proxy) and 5762 + 10*i (a second GCS).
# With sim_vehicle.py, MAVProxy takes TCP 5760: use  connection: udpin:127.0.0.1:14550  (its
# --out), or tcp:127.0.0.1:5762 (SERIAL1), never 5760.
# PX4 (not tried here): `px4 -i i` sends MAVLink to UDP 14540 + i with MAV_SYS_ID = i + 1; use
#   connection: udpin:127.0.0.1:1454<i>  and  autopilot: px4.
# signing_key: "" = signing off; otherwise a passphrase (hashed with SHA-256) or 64 hex digits.
# battery_capacity_s: full-pack endurance in vehicle seconds until the observed drain is known
# (SITL's default 3.3 Ah pack: ~385 s measured; 360 stated, as the scenario's endurance_s).
/**:
  ros__parameters:
    scenario_file: config/scenarios/sitl_copter.yaml
/planner:
  ros__parameters:
    mode: non_collaborative   # each vehicle flies its own SN-group (collaborative gives uav_2 all 8)
/coordinator:
  ros__parameters:
    status_timeout_s: 3.0
/uav_1/uav_proxy:
  ros__parameters:
    uav_id: uav_1
    backend: mavlink
    connection: tcp:127.0.0.1:5760
    target_system: 1
    target_component: 1
    autopilot: ardupilot
    signing_key: ""
    heartbeat_timeout_s: 3.0
    connect_timeout_s: 60.0
    battery_capacity_s: 360.0
/uav_2/uav_proxy:
  ros__parameters:
    uav_id: uav_2
    backend: mavlink
    connection: tcp:127.0.0.1:5770
    target_system: 2
    target_component: 1
    autopilot: ardupilot
    signing_key: ""
    heartbeat_timeout_s: 3.0
    connect_timeout_s: 60.0
    battery_capacity_s: 360.0
