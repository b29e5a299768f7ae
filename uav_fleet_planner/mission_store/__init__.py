"""Mission state on disk: one SQLite database (WAL) per node and mission.

ROS-free; the nodes call it and commit each change before they publish it, so a node killed
with ``-9`` and started again with the same parameters carries on where it was.

Where the files live (:func:`state_dir`): the ``state_dir`` node parameter when set, else
``$UAV_FLEET_STATE_DIR``, else ``$ROS_HOME/uav_fleet``, else ``~/.ros/uav_fleet``. One mission
is one folder ``<state_dir>/<mission_id>/`` holding one ``<node>.sqlite`` per node
(:func:`store_path`); a new mission id, or ``new=True`` (the nodes' ``new_mission``
parameter), starts clean.
"""

from .store import (
    DEFAULT_MISSION_ID,
    STATE_DIR_ENV,
    DroppedUav,
    MissionStore,
    StoreError,
    UploadRecord,
    forget,
    state_dir,
    store_path,
)

__all__ = ["DEFAULT_MISSION_ID", "STATE_DIR_ENV", "DroppedUav", "MissionStore", "StoreError", "UploadRecord",
           "forget", "state_dir", "store_path"]
