"""ROS-free MAVLink bridge: mission items, the mission/command protocols, the link, an emulator.

Importing this package selects MAVLink 2 in pymavlink (needed for ``mission_type`` and
signing) before :mod:`pymavlink.mavutil` builds its dialect.
"""

import os

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("ardupilotmega")
