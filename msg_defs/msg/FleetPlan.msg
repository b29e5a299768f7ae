# The plan of the whole fleet.
std_msgs/Header header             # stamp: when the plan was published (sim time under use_sim_time); frame "map"
uint32 plan_id                     # 0 = the first plan; +1 per re-plan
string scenario_name               # Scenario.name of the scenario planned
string mode                        # collaborative | non_collaborative
string algorithm                   # memetic | paper
uint32 seed                        # seed of every stochastic step (same seed, same plan)
Route[] routes                     # one per UAV of the scenario (empty for a dropped UAV)
uint32[] abandoned_sensor_ids      # alive sensors no route reads
string[] abandoned_reasons         # one per abandoned_sensor_ids entry
string[] dead_uav_ids              # UAVs out of the mission (dropped, failed, lost): their routes are empty for good
uint32[] collected_sensor_ids      # sensors read before this plan was made (planned no more)
UavMetrics[] metrics               # Table 1 per UAV, in the order of routes
float64 collected_priority         # summed priority rho of the sensors on the routes (= sum of metrics[].collected_priority)
float64 collected_priority_share   # collected_priority over the priority of every alive sensor still to collect, 0..1
