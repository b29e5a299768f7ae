# UAV proxy parameters for 4 SITL vehicles on the MAVLink backend.
#
# ArduCopter (active below): `sim_vehicle.py -v ArduCopter -I i --sysid i+1` for i = 0..3;
# instance i waits for a TCP client on 5760 + 10*i before it boots.
# PX4 (alternative): `px4 -i i` sends MAVLink to UDP 14540 + i with MAV_SYS_ID = i + 1; per
# vehicle use  connection: udpin:127.0.0.1:1454<i>  and  autopilot: px4  (commented lines).
# signing_key: "" = signing off; otherwise a passphrase (hashed with SHA-256) or 64 hex digits.
# No scenario_file: the built-in default scenario (4 UAVs); each UAV's battery endurance is its
# scenario endurance_s (the proxy has no parameter for it). Start vehicle i's SITL with its home
# at the scenario's start position of uav_<i+1> (missions end with a LAND at the dock).
# Every key here is a parameter UavProxyNode declares (test/nodes/test_mavlink_fleet.py checks it).
/uav_1/uav_proxy:
  ros__parameters:
    uav_id: uav_1
    backend: mavlink
    connection: tcp:127.0.0.1:5760
    # connection: udpin:127.0.0.1:14540
    target_system: 1
    target_component: 1
    autopilot: ardupilot
    # autopilot: px4
    signing_key: ""
    heartbeat_timeout_s: 3.0
/uav_2/uav_proxy:
  ros__parameters:
    uav_id: uav_2
    backend: mavlink
    connection: tcp:127.0.0.1:5770
    # connection: udpin:127.0.0.1:14541
    target_system: 2
    target_component: 1
    autopilot: ardupilot
    # autopilot: px4
    signing_key: ""
    heartbeat_timeout_s: 3.0
/uav_3/uav_proxy:
  ros__parameters:
    uav_id: uav_3
    backend: mavlink
    connection: tcp:127.0.0.1:5780
    # connection: udpin:127.0.0.1:14542
    target_system: 3
    target_component: 1
    autopilot: ardupilot
    # autopilot: px4
    signing_key: ""
    heartbeat_timeout_s: 3.0
/uav_4/uav_proxy:
  ros__parameters:
    uav_id: uav_4
    backend: mavlink
    connection: tcp:127.0.0.1:5790
    # connection: udpin:127.0.0.1:14543
    target_system: 4
    target_component: 1
    autopilot: ardupilot
    # autopilot: px4
    signing_key: ""
    heartbeat_timeout_s: 3.0
