"""``uav-fleet bench``: the planner against OR-Tools and PyVRP, every result checked by
:func:`~uav_fleet_planner.core.problem.check_routes`.

``top`` loads the Chao, Golden & Wasil TOP benchmark, ``peers`` adapts OR-Tools and PyVRP to
:class:`~uav_fleet_planner.core.problem.Problem`, ``runner`` runs and summarises, ``cli``
registers the sub-command.
"""
