"""The mission's rules, ROS-free: the sensor ledger (:mod:`.ledger`), drop-out detection
(:mod:`.dropout`), the flight log (:mod:`.flight_log`) and the mission monitor
(:mod:`.monitor`), which takes the fleet's events and returns what the coordinator must do."""
