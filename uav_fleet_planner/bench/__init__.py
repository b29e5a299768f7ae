"""Benchmarks of the planner against OR-Tools and PyVRP (the ``[bench]`` extra), every result
checked by :func:`~uav_fleet_planner.core.problem.check_routes`.

``top`` loads the Chao, Golden & Wasil TOP benchmark, ``peers`` adapts OR-Tools and PyVRP to
:class:`~uav_fleet_planner.core.problem.Problem`, ``runner`` runs and summarises, ``scale`` makes
large scenarios; ``uav_fleet_planner.cli.bench`` is the sub-command.
"""
