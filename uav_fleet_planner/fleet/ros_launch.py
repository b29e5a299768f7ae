"""The launch files' side of the fleet description: ``launch_ros`` Node actions from :func:`.description.fleet_nodes`.

Imported only by ``launch/*.launch.py`` (``launch`` and ``launch_ros`` come with a stock ROS 2
install, not from PyPI). The arguments are :data:`.description.ARGUMENTS`, the same the
``fleet`` runner takes, and the nodes are the runner's. Node namespaces are relative, so a
parent launch file's ``PushRosNamespace`` (or a ``GroupAction`` with one) moves the whole fleet;
the supervised nodes get ``respawn`` with ``respawn_delay`` unless ``respawn:=false``. On
Ctrl-C, launch escalates to SIGTERM after ``sigterm_timeout`` (here 10 s unless given), beyond
the 8 s within which every node ends by itself after a SIGINT (``nodes.lifecycle.STOP_TIMEOUT_S``).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from ..core.scenario import ScenarioError
from ..mission_store import StoreError
from .description import ARGUMENTS, FleetArgs, FleetError, fleet_nodes, fleet_scenario, fleet_scenario_file, \
    fresh_start
from .runner import PACKAGE, package_path

#: Seconds from SIGINT to launch's SIGTERM unless ``sigterm_timeout:=`` says otherwise: more than
#: the nodes' own stop guarantee, so that a node busy under load still ends cleanly.
SIGTERM_TIMEOUT_S = "10"


def _nodes(context: LaunchContext, sitl: bool) -> list[Node]:
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    fixed = {"backend": "mavlink", "sitl_config": LaunchConfiguration("sitl_config").perform(context)} if sitl else {}
    base = context.launch_configurations.get("ros_namespace", "") or ""  # pushed by a parent launch file
    try:
        args = FleetArgs.from_strings(values, **fixed)
        scenario = fleet_scenario(args)
        folder = Path(tempfile.mkdtemp(prefix="uav_fleet_")) if args.uav_ids or args.count else Path()
        entries = fresh_start(fleet_nodes(args, scenario, fleet_scenario_file(args, scenario, folder), base), base)
    except (FleetError, ScenarioError, StoreError) as e:
        raise RuntimeError(f"fleet: {e}") from None  # ros2 launch prints it as one error line
    return [Node(package=PACKAGE, executable=e.executable, name=e.name, namespace=e.namespace or None,
                 parameters=[e.parameters], remappings=list(e.remappings), respawn=e.respawn,
                 respawn_delay=e.respawn_delay_s, output="screen",
                 sigterm_timeout=LaunchConfiguration("sigterm_timeout", default=SIGTERM_TIMEOUT_S))
            for e in entries]


def fleet_launch_description(sitl: bool) -> LaunchDescription:
    """The simulated fleet, or with ``sitl`` the SITL fleet (config/fleet_sitl.yaml)."""
    declared = list(ARGUMENTS)
    if sitl:
        declared.append(("sitl_config", str(package_path("share", PACKAGE, "config", "fleet_sitl.yaml")),
                         "SITL params file: each proxy's /<uav>/uav_proxy MAVLink section"))
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in declared),
        OpaqueFunction(function=_nodes, kwargs={"sitl": sitl}),
    ])
