"""ROS-free MAVLink bridge: mission items, the mission/command protocols, the link, signing, a fence.

The vehicle emulator the tests fly against is :mod:`uav_fleet_planner.testing.emulator`.

Importing this package selects MAVLink 2 in pymavlink (needed for ``mission_type`` and
signing) before :mod:`pymavlink.mavutil` builds its dialect.
"""

import os

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("ardupilotmega")
