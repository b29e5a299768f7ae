# A field day on two ArduCopter SITL vehicles: a campaign of sorties over
# config/scenarios/sitl_campaign.yaml (run from the repository root). docs/sitl.md "Field day"
# has the commands. Both SITLs start at the dock:
#   arducopter -S --model + --speedup 4 -I <i> --sysid <i+1> --home -37.8278,145.3525,500,0 --defaults copter.parm
# uav_1's battery is swapped between sorties (its SITL stopped and started again in its folder:
# a new boot); uav_2 stays on the dock and is ready at any battery of 20 % or more.
/**:
  ros__parameters:
    scenario_file: config/scenarios/sitl_campaign.yaml
/planner:
  ros__parameters:
    campaign: true
    recharge_s: 30.0          # on the dock between the last landing and the next launch (s)
    campaign_horizon_s: 600.0 # no sortie launches after this (s since the first launch)
/coordinator:
  ros__parameters:
    status_timeout_s: 5.0
/uav_1/uav_proxy:
  ros__parameters:
    uav_id: uav_1
    backend: mavlink
    connection: tcp:127.0.0.1:5760
    target_system: 1
    battery_capacity_s: 360.0
    turnaround_battery_pct: 95.0   # ready again after a swap (or ~/confirm_swap)
/uav_2/uav_proxy:
  ros__parameters:
    uav_id: uav_2
    backend: mavlink
    connection: tcp:127.0.0.1:5770
    target_system: 2
    battery_capacity_s: 360.0
    turnaround_battery_pct: 20.0   # "charging" on the dock: SITL's battery does not charge
