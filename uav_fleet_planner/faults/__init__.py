"""The fault campaign (``make faults``): the graph as separate processes, one fault per row.

Each row starts the installed executables (sim_clock, planner, coordinator, one sim uav_proxy
per UAV) on a new mission, injects one fault after take-off (kill -9 of a node kind with and
without a restart, UAVs lost, a proxy frozen and resumed, UDP loss on loopback, poisoned input),
waits for the coordinator to finish the mission, and prints one table row: mission finished,
collected, abandoned by reason, pending/assigned (must be 0), collected twice (must be 0),
recovery time. See :mod:`.campaign`.
"""
