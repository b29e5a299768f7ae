"""config/fleet.rviz: installed to share/, fixed frame map, and a display for each published view topic."""

from __future__ import annotations

from pathlib import Path

import yaml

from uav_fleet_planner.core.default_scenario import load_default_scenario

ROOT = Path(__file__).resolve().parents[1]
INSTALLED = ROOT / "install" / "uav_fleet_planner" / "share" / "uav_fleet_planner" / "config" / "fleet.rviz"


def test_rviz_config_shows_markers_and_every_uavs_path_and_pose_in_frame_map() -> None:
    """Each display's QoS matches its publisher: latched markers/paths TRANSIENT_LOCAL, poses VOLATILE."""
    assert INSTALLED.is_file()
    manager = yaml.safe_load(INSTALLED.read_text())["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "map"
    shown = {d["Topic"]["Value"]: (d["Class"], d["Topic"]["Durability Policy"])
             for d in manager["Displays"] if "Topic" in d}
    want = {"/fleet/markers": ("rviz_default_plugins/MarkerArray", "Transient Local")}
    for u in load_default_scenario().uavs:
        want[f"/{u.id}/path"] = ("rviz_default_plugins/Path", "Transient Local")
        want[f"/{u.id}/pose"] = ("rviz_default_plugins/Pose", "Volatile")
    assert shown == want
    assert manager["Views"]["Current"]["Class"] == "rviz_default_plugins/TopDownOrtho"
