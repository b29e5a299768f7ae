# Two ArduCopter SITL vehicles (arducopter V4.5.6 binary, see docs/sitl.md; default 3.3 Ah pack: SIM_BATT_CAP_AH
# unchanged) over 8 sensors within 110 m of the dock: a mission of about 2.5 simulated minutes each.
# Endurance matches the pack as measured: SYS_STATUS battery_remaining drops ~0.26 %/s in cruise and
# hover (a full pack ~385 s; 360 s stated), take-off to 10 m costs ~2 %. speed_mps is below the
# ~5 m/s ArduCopter averages over 80 m legs (it accelerates and brakes at each waypoint); t0_s covers
# take-off (~8 s) and the landing descent (~20 s at LAND_SPEED). Holds are whole seconds
# (hold_step_s: 1), as ArduPilot stores them. Start each SITL with --home at its UAV's start
# (uav_1 -37.8278,145.3525; uav_2 -37.8278,145.3529556 i.e. 40 m east), altitude 500.
name: sitl_copter
bounds: {x_min: -150, x_max: 150, y_min: -150, y_max: 150}
origin: {lat: -37.8278, lon: 145.3525, alt: 500}
dock: {x: 0, y: 0}
link_range_m: 20
hover: {link_rate_Bps: 250000, hello_s: 3, hold_step_s: 1}
uavs:
  - {id: uav_1, start: {x: 0, y: 0}, speed_mps: 4, endurance_s: 360, reserve_s: 60, t0_s: 50, altitude_m: 10}
  - {id: uav_2, start: {x: 40, y: 0}, speed_mps: 4, endurance_s: 360, reserve_s: 60, t0_s: 50, altitude_m: 10}
sensors:
  - {id: 1, x: 60, y: 40, buffer_bytes: 100000}
  - {id: 2, x: 70, y: 50, buffer_bytes: 100000}
  - {id: 3, x: -50, y: 60, buffer_bytes: 100000}
  - {id: 4, x: -60, y: 70, buffer_bytes: 100000}
  - {id: 5, x: 80, y: -50, buffer_bytes: 100000}
  - {id: 6, x: -70, y: -40, buffer_bytes: 100000}
  - {id: 7, x: -60, y: -55, buffer_bytes: 100000}
  - {id: 8, x: 0, y: 90, buffer_bytes: 100000}
