"""rosbag2 (MCAP) writing and reading: rclpy's CDR bytes decode with the registered message types."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from rclpy.serialization import serialize_message

from geometry_msgs.msg import Point
from uav_fleet_msgs.msg import FleetPlan, Route, RouteWaypoint, UavMetrics
from uav_fleet_planner.nodes.recorder import msg_folder
from uav_fleet_planner.recording.bag import BagWriter, free_bag_path, read_bag, typestore


def test_project_messages_written_as_cdr_read_back_equal(tmp_path: Path) -> None:
    """A FleetPlan serialised by rclpy is stored with its definition and decodes field for field."""
    store = typestore(msg_folder())
    plan = FleetPlan(plan_id=3, scenario_name="s", mode="collaborative", seed=7, collected_priority=12.5,
                     routes=[Route(uav_id="uav_1", plan_id=3, dock=Point(x=1.0, y=2.0),
                                   waypoints=[RouteWaypoint(cp_id=4, sensor_ids=[5, 6], arrival_s=10.0)])],
                     metrics=[UavMetrics(uav_id="uav_1", collected_priority=12.5)])
    bag = BagWriter(tmp_path / "b", store)
    bag.add_topic("/fleet/plan", "uav_fleet_msgs/msg/FleetPlan", latched=True, depth=1)
    for t in (5, 9):
        bag.write("/fleet/plan", t * 10**9, serialize_message(plan))
    bag.close()
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (topic,) = meta["topics_with_message_count"]
    assert topic["message_count"] == 2 and topic["topic_metadata"]["type"] == "uav_fleet_msgs/msg/FleetPlan"
    assert topic["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    contents = read_bag(tmp_path / "b", store)
    assert [t for t, _ in contents.messages["/fleet/plan"]] == [5 * 10**9, 9 * 10**9]
    got = contents.messages["/fleet/plan"][0][1]
    assert (got.plan_id, got.seed, got.collected_priority, got.routes[0].dock.y) == (3, 7, 12.5, 2.0)
    assert list(got.routes[0].waypoints[0].sensor_ids) == [5, 6] and got.metrics[0].uav_id == "uav_1"


def test_an_existing_bag_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(FileExistsError, match="bag_path: .* already exists"):
        BagWriter(tmp_path, typestore(None))


def test_a_restarted_recorder_takes_the_next_free_bag_folder(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    assert free_bag_path(bag) == bag
    bag.mkdir()
    (tmp_path / "bag_1").mkdir()
    assert free_bag_path(str(bag)) == tmp_path / "bag_2"
