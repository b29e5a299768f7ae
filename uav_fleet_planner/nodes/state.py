"""The parameters that place a node's mission state on disk, and the store they open.

Every node declares ``mission_id`` (default ``default``), ``state_dir`` (empty: see
:func:`~..mission_store.state_dir`) and ``new_mission`` (true: forget what an earlier run of
this node left for this mission). A node restarted with the same parameters resumes.
"""

from __future__ import annotations

from rclpy.node import Node

from ..mission_store import DEFAULT_MISSION_ID, MissionStore
from .parameters import Param, declare

#: The parameters every node with a mission store declares.
STATE_PARAMETERS = (
    Param("mission_id", DEFAULT_MISSION_ID, "Mission id: a node started again with the same id resumes it"),
    Param("state_dir", "", "Folder of the mission state files; empty = $UAV_FLEET_STATE_DIR, else "
          "$ROS_HOME/uav_fleet, else ~/.ros/uav_fleet"),
    Param("new_mission", False, "Start this mission id afresh, deleting this node's earlier state"),
)


def open_node_store(node: Node) -> MissionStore:
    """Declare the state parameters on ``node`` and open its store; raises StoreError."""
    values = declare(node, STATE_PARAMETERS)
    mission_id, directory, new = values["mission_id"], values["state_dir"], values["new_mission"]
    store = MissionStore.open(str(mission_id), node.get_fully_qualified_name(), str(directory), new=bool(new))
    node.get_logger().info(f"mission {mission_id}: state in {store.path}"
                           + (" (resumed)" if store.resumed else ""))
    return store


def close_node_store(node: Node) -> None:
    """Close the store :func:`open_node_store` gave ``node`` (its ``store``), if any, once."""
    store = getattr(node, "store", None)
    if store is not None:
        store.close()
        node.store = None
