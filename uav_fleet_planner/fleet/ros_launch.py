"""The launch files' side of the fleet description: ``launch_ros`` Node actions from :func:`.description.fleet_nodes`.

Imported only by ``launch/*.launch.py`` (``launch`` and ``launch_ros`` come with a stock ROS 2
install, not from PyPI). The arguments are :data:`.description.ARGUMENTS`, the same the
``fleet`` runner takes, and the nodes are the runner's.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from .description import ARGUMENTS, FleetArgs, fleet_nodes, fleet_scenario, fleet_scenario_file
from .runner import PACKAGE, package_path


def _nodes(context: LaunchContext, fixed: dict) -> list[Node]:
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    args = FleetArgs.from_strings(values, **fixed)
    scenario = fleet_scenario(args)
    folder = Path(tempfile.mkdtemp(prefix="uav_fleet_")) if args.uav_ids or args.count else Path()
    return [Node(package=PACKAGE, executable=e.executable, name=e.name, namespace="/" + e.namespace,
                 parameters=[e.parameters], output="screen")
            for e in fleet_nodes(args, scenario, fleet_scenario_file(args, scenario, folder))]


def fleet_launch_description(sitl: bool) -> LaunchDescription:
    """The simulated fleet, or with ``sitl`` the SITL fleet (config/fleet_sitl.yaml)."""
    fixed = {"backend": "mavlink",
             "sitl_config": str(package_path("share", PACKAGE, "config", "fleet_sitl.yaml"))} if sitl else {}
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in ARGUMENTS),
        OpaqueFunction(function=_nodes, kwargs={"fixed": fixed}),
    ])
