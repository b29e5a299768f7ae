# Parameters of the planner node:
#   ros2 run uav_fleet_planner planner --ros-args --params-file config/planner.yaml
/**/planner:                   # /** also matches a planner moved into a namespace (-r __ns:=/fleetA)
  ros__parameters:
    scenario_file: ""          # scenario YAML (config/scenarios/README.md); "" = built-in Mount Dandenong 128
    mode: collaborative        # collaborative | non_collaborative
    algorithm: memetic         # memetic (the project's planner) | paper (section 3 / Algorithm 1 as published)
    seed: 0                    # every stochastic step; same seed + same settings -> same plan
    time_limit_s: 0.0          # wall-clock cap of the first plan (s); 0 = none: it ends on generations (same seed, same plan)
    replan_time_limit_s: 0.5   # wall-clock budget of a re-plan (s)
    replan_margin_s: 60.0      # battery (s) held back in a re-plan for the flight while it is computed
    population: 30             # DE population i_max
    generations: 20            # DE generations t_max (about 2 s on the default scenario)
    f_m: 0.5                   # DE mutation scale F_M (eq. 9)
    f_c: 0.9                   # DE crossover factor F_c (eqs. 10-11)
